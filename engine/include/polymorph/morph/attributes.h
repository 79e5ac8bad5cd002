#pragma once
// Surface attributes (normals, colors, UVs) of A and of B carried to the merged mesh
// (the paper's section 6.3), blended by the morph parameter t.
//
// Attributes are per corner on the inputs (seams), so the result is a list of *output vertices*:
// a merged vertex together with one set of attribute values. A merged vertex that lies on a seam
// of A or B becomes several output vertices with the same trajectory.

#include <array>
#include <string>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"
#include "polymorph/overlay/merged_mesh.h"

namespace polymorph::morph {

struct MorphAttributes {
  std::vector<int> vertex;                  ///< merged vertex of each output vertex
  std::vector<std::array<int, 3>> faces;    ///< merged faces re-indexed to output vertices (same order)
  std::vector<Vec3> normal_a, normal_b;     ///< unit normals per output vertex (empty when absent)
  std::vector<Vec4> color_a, color_b;       ///< RGBA in [0, 1] (empty when neither input has colors)
  std::vector<Vec2> uv_a, uv_b;             ///< texture coordinates (empty when an input has none)
  bool same_texture = true;  ///< A and B use one texture: UVs interpolate; else both are kept and cross-fade

  size_t size() const { return vertex.size(); }
  bool has_normals() const { return !normal_a.empty(); }
  bool has_colors() const { return !color_a.empty(); }
  bool has_uvs() const { return !uv_a.empty() && !uv_b.empty(); }
  /// Blended values of output vertex i at Bezier parameter t (normals renormalized).
  Vec3 normal(size_t i, double t) const;
  Vec4 color(size_t i, double t) const;
  Vec2 uv(size_t i, double t) const;  ///< only meaningful when same_texture
};

struct AttributeOptions {
  bool normals = true;   ///< carry normals (the inputs' corner normals, else area-weighted vertex normals)
  bool colors = true;    ///< carry colors when A or B has them (the other side defaults to white)
  bool uvs = true;       ///< carry UVs when both have them
  /// Texture names (e.g. io::MeshData::texture_name): equal names mean one shared texture.
  std::string texture_a{}, texture_b{};
  /// Corner values closer than this are one value (seams split only where values differ).
  double merge_tolerance = 1e-9;
};

/// Carries the attributes of the refined inputs `mesh_a`, `mesh_b` (the Decomposition's meshes,
/// which `merged.on_a` / `on_b` and `face_a` / `face_b` refer to) to every merged corner:
/// barycentric interpolation of the corner values of the input face that contains the merged face.
/// \throw Error kInvalidArgument when the merged mesh refers to faces the inputs do not have.
MorphAttributes carry_attributes(const MergedMesh& merged, const SurfaceMesh& mesh_a, const SurfaceMesh& mesh_b,
                                 const AttributeOptions& opt = {});

/// Area-weighted vertex normals of the merged faces at the given positions (#V unit vectors).
std::vector<Vec3> vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces);

}  // namespace polymorph::morph
