#pragma once
// Mesh validation on raw (welded) triangle soups: topology, genus, and what blocks morphing.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/core/error.h"
#include "polymorph/mesh/mesh_data.h"
#include "polymorph/mesh/surface_mesh.h"

namespace polymorph {

/// One problem found by validate(): a stable code (error_code_name gives its snake_case name), a
/// message naming the element, and machine-readable details (counts, example ids).
struct MeshProblem {
  ErrorCode code;
  std::string message;
  nlohmann::json details = nlohmann::json::object();
};

/// What validate() found; the fields match `polymorph info`.
struct MeshReport {
  size_t vertices = 0;   ///< referenced vertices
  size_t faces = 0;      ///< triangles
  size_t edges = 0;      ///< distinct undirected edges
  long euler = 0;        ///< V - E + F
  int genus = -1;        ///< from the Euler characteristic; -1 when not a manifold surface
  bool closed = false;   ///< no boundary edges (and edge-manifold)
  bool manifold = false; ///< every edge has <= 2 faces and every vertex one fan
  bool oriented = false; ///< every interior edge is used once in each direction
  bool orientable = false; ///< faces can be flipped so that it is oriented
  size_t components = 0; ///< connected pieces (faces joined by shared vertices)
  size_t boundary_edges = 0;
  size_t boundary_loops = 0;
  double area = 0;
  Vec3 bbox_min = Vec3::Zero(), bbox_max = Vec3::Zero();
  size_t welded_vertices = 0;       ///< merged by welding (filled in by the loader)
  size_t unreferenced_vertices = 0; ///< in the input but used by no face
  std::vector<MeshProblem> problems;  ///< every one blocks morphing, most fundamental first

  /// True when the mesh can be morphed: nothing in `problems`.
  bool usable() const { return problems.empty(); }
  bool has(ErrorCode c) const;
  /// The JSON object that `polymorph info` prints.
  nlohmann::json to_json() const;
  /// Throws the first problem as Error. \throw Error
  void throw_if_unusable() const;
};

/// Checks a welded triangle soup: works on any input, also one that cannot be built as a halfedge
/// mesh (non-manifold, inconsistently oriented, out-of-range indices). Problem codes:
/// kEmptyMesh, kIndexOutOfRange, kNonFiniteCoordinate, kDegenerateFace (repeated vertex or zero
/// area), kNonManifoldEdge, kNonManifoldVertex, kInconsistentOrientation,
/// kMultipleComponents, kOpenBoundary (count and one example edge).
MeshReport validate(const MeshData& welded);
/// The same checks on a halfedge mesh.
MeshReport validate(const SurfaceMesh& mesh);

/// Whether two meshes can be morphed into each other: both closed, connected, manifold,
/// orientable and of equal genus. `reason` says why not (naming A or B).
struct HomeomorphismCheck {
  bool ok = false;
  std::string reason;
  explicit operator bool() const { return ok; }
};
HomeomorphismCheck homeomorphic(const MeshReport& a, const MeshReport& b);
HomeomorphismCheck homeomorphic(const SurfaceMesh& a, const SurfaceMesh& b);
/// \throw Error kNotHomeomorphic with the reason (or the first problem of A or B).
void require_homeomorphic(const MeshReport& a, const MeshReport& b);

}  // namespace polymorph
