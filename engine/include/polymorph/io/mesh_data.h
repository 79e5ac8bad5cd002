#pragma once
// Raw triangle data as read from a file, before welding and validation.

#include <array>
#include <string>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::io {

/// #V positions, #F triangles (ids into positions), and optional per-corner attributes
/// (#F*3 entries each, corner k of triangle f at index 3f+k; empty when the file has none).
struct MeshData {
  std::vector<Vec3> positions;
  std::vector<std::array<int, 3>> triangles;
  std::vector<Vec3> corner_normals;
  std::vector<Vec2> corner_uvs;
  std::vector<Vec4> corner_colors;
  std::string texture_name;  ///< base color texture of the first material, when the file names one
  size_t source_faces = 0;   ///< faces in the file before triangulation (0: same as triangles)
};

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
