#pragma once
// Raw triangle data as a reader produces it, before welding, validation and building a
// SurfaceMesh. It sits in mesh/ (below io/) so that validation can check a raw soup without
// mesh/ depending on io/; io/mesh_data.h adds the welding and conversion on top of it.

#include <array>
#include <string>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph {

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

}  // namespace polymorph
