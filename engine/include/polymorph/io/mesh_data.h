#pragma once
// Welding raw triangle data (MeshData, from mesh/mesh_data.h) and turning it into a SurfaceMesh.

#include "polymorph/mesh/mesh_data.h"
#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::io {

/// The raw triangle data (positions, triangles, per-corner attributes) every reader returns;
/// defined in mesh/ so that validation does not depend on io/.
using MeshData = polymorph::MeshData;

struct WeldOptions {
  bool weld = true;        ///< merge vertices with equal positions
  double tolerance = 0.0;  ///< > 0: also merge vertices closer than this (absolute distance)
};

struct WeldResult {
  MeshData data;          ///< positions merged, triangles re-indexed, corner attributes unchanged
  size_t merged = 0;      ///< how many input vertices were merged into another
  size_t unreferenced = 0;  ///< vertices no triangle uses (dropped)
};

/// Merges vertices that share a position (exactly, or within tolerance) and drops unreferenced
/// ones. Corner attributes are kept per corner, so seams stay seams.
WeldResult weld(const MeshData& in, const WeldOptions& opt = {});

/// Builds the halfedge mesh, copying corner attributes onto halfedges.
/// \throw Error as SurfaceMesh::from_triangles.
SurfaceMesh to_surface_mesh(const MeshData& data);

}  // namespace polymorph::io
