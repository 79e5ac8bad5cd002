#pragma once
// Internal to param: the polygon boundary of one patch on both meshes.

#include <vector>

#include "polymorph/param/map_patches.h"

namespace polymorph::param_detail {

/// One vertex of a patch boundary loop.
struct BoundaryEntry {
  Vertex v;
  int side = -1;     ///< polygon side it starts (corner) or lies on
  double t = 0.0;    ///< forward parameter on that side's chain
  bool corner = false;
};

struct PatchBoundary {
  std::vector<PolygonSide> sides;
  std::vector<BoundaryEntry> a, b;  ///< counter-clockwise loops starting at polygon corner 0
};

/// Builds the boundary loops of patch p from its chain cycle and the plan's parameters, and
/// checks that each loop is a simple cycle of the mesh with the patch on its left.
/// \throw Error kMappingFailed naming the patch and the mesh otherwise.
PatchBoundary patch_boundary(const Decomposition& d, const MappingPlan& plan, int p);

/// Forward parameters of a chain path with exact values at the knots and arc length between.
/// \throw Error kMappingFailed when a stretch between two knots has zero length.
std::vector<double> chain_parameters(const SurfaceMesh& mesh, const std::vector<Vertex>& path,
                                     const std::vector<double>& knots,
                                     const std::vector<int>& knot_index, int chain, char mesh_name);

}  // namespace polymorph::param_detail
