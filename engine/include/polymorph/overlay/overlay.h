#pragma once
// Overlay of a mapped patch pair (paper sections 5.4-5.5): the A and B triangulations of one
// convex polygon are merged into one triangulation that contains every vertex and edge of
// both, plus a vertex at every crossing of an A edge with a B edge.
//
// Method: every interior edge of A is traced through B by a straight walk from the location of
// its first end (and every interior edge of B through A), so the cost is proportional to the
// input plus the crossings. All decisions use the exact orientation predicate on input
// coordinates only (never on constructed crossing points); polygon-side points are handled
// symbolically by their chain parameter. Each cell of the overlay is the intersection of one
// A triangle and one B triangle (a convex polygon); it is assembled from the directed pieces
// of edges that have it on their left and triangulated without zero-area triangles using the
// combinatorial knowledge of which cell corners lie on a common side.

#include <array>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "polymorph/overlay/merged_mesh.h"
#include "polymorph/param/patch_map.h"
#include "polymorph/param/polygon_border.h"

namespace polymorph {

/// One vertex of a planar overlay. Local ids refer to PatchMap::a / PatchMap::b.
struct PlanarVertex {
  MergedOrigin origin = MergedOrigin::kVertexA;
  int a = -1, b = -1;            ///< local input vertex, or -1
  int a_edge = -1, b_edge = -1;  ///< local input edge (into PlanarOverlay::edges_a/b) it lies on, or -1
  int a_tri = -1, b_tri = -1;    ///< local triangle of A / of B holding the point
  Vec3 a_bary = Vec3::Zero();    ///< weights w.r.t. PatchMap::a.triangles[a_tri] corners
  Vec3 b_bary = Vec3::Zero();
  Vec2 uv = Vec2::Zero();        ///< position in the polygon
  int side = -1;                 ///< polygon side for points on the polygon boundary, else -1
  double t = 0.0;                ///< chain parameter on that side's chain (boundary points)
  bool corner = false;           ///< a polygon corner
};

struct PlanarOverlayStats {
  int crossings = 0;           ///< A edge x B edge proper crossings
  int identical_vertices = 0;  ///< A vertex == B vertex (corners included)
  int a_on_b_edges = 0;        ///< A vertices in the interior of a B edge
  int b_on_a_edges = 0;
  int overlapping_pieces = 0;  ///< edge pieces lying on an A edge and a B edge at once
  int cells = 0;               ///< convex cells (A triangle x B triangle intersections)
  long walk_steps = 0;         ///< faces and vertices visited by all walks
  int snap_bits = 0;           ///< grid used for interior points (0: none)
};

struct OverlayOptions {
  /// Interior points are rounded to multiples of 2^-snap_bits (0: not at all) before the exact
  /// overlay. Configurations that are degenerate up to the mapping's round-off (symmetric
  /// meshes: an edge through a vertex, two edges along one line) then become exactly
  /// degenerate and are merged by the explicit cases instead of producing cells far below
  /// double resolution. When rounding would invert a triangle, a finer grid is used.
  int snap_bits = 32;
};

/// The merged triangulation of one polygon.
struct PlanarOverlay {
  int patch = -1;
  std::vector<PlanarVertex> vertices;
  std::vector<std::array<int, 3>> triangles;  ///< counter-clockwise
  std::vector<int> triangle_a, triangle_b;    ///< per triangle: the A / B input triangle (cell) holding it
  std::vector<std::array<int, 2>> edges_a, edges_b;  ///< local input edges (vertex pairs)
  PlanarOverlayStats stats;
};

// side_point and overlay_border_point (the polygon border points both inputs are snapped to)
// are in polymorph/param/polygon_border.h.

/// Overlays the two triangulations of `map`.
/// \pre map.a and map.b triangulate the convex polygon map.corners, counter-clockwise, with
///      their boundary loops on the polygon sides (as produced by map_patch).
/// \throw Error kOverlayFailed naming the patch, mesh and element when an input is not such a
///        triangulation (inverted triangle, a boundary vertex off its side, an interior edge
///        along a side, a point outside the polygon). Interior points are snapped first
///        (OverlayOptions::snap_bits); vertex records and triangles use the snapped positions.
PlanarOverlay overlay_patch(const PatchMap& map, const OverlayOptions& opt = {});

/// One patch's share of the merged mesh before joining: every overlay vertex with its
/// records (points on A and B, origin, ids, chain data) and the triangles in local ids.
struct MergedPatchPart {
  static constexpr std::uint64_t kInterior = ~std::uint64_t{0};
  int patch = -1;
  MergedMesh mesh;
  std::vector<std::uint64_t> border_key;  ///< per vertex: (A vertex, B vertex) identity on the net, or kInterior
};

/// Builds the one closed MergedMesh from the planar overlays of the patches of `d`, joining
/// them along the chains: boundary vertices are shared by their (A vertex, B vertex) identity.
class MergedMeshBuilder {
 public:
  explicit MergedMeshBuilder(const Decomposition& d);
  /// The costly half of add: converts one overlay into a part. Does not touch the builder, so
  /// parts of different patches can be prepared on several threads at once.
  /// \throw Error kOverlayFailed when the map does not match d.
  MergedPatchPart prepare(const PatchMap& map, const PlanarOverlay& overlay) const;
  /// Joins a prepared part (any order of patches): shares its border vertices, appends the rest.
  void add(const MergedPatchPart& part);
  /// prepare + add. \throw Error kOverlayFailed when the map does not match d.
  void add(const PatchMap& map, const PlanarOverlay& overlay);
  const MergedMesh& mesh() const { return mesh_; }
  MergedMesh take() { return std::move(mesh_); }

 private:
  const Decomposition* d_;
  MergedMesh mesh_;
  std::vector<int> feature_of_a_;  ///< per vertex of d.mesh_a: feature index or -1
  /// Merged vertex of each polygon-border point, keyed by its (A vertex, B vertex) identity.
  std::unordered_map<std::uint64_t, int> border_ids_;
};

/// overlay_patch for every map, then MergedMeshBuilder in patch order.
MergedMesh merge_patches(const Decomposition& d, const std::vector<PatchMap>& maps, const OverlayOptions& opt = {});

/// The invariants of a merged mesh (tests check them on every pair; the CLI reports them).
struct MergedInvariants {
  bool manifold = false;       ///< builds as an oriented 2-manifold (consistently oriented)
  bool closed = false;
  int components = 0;
  int genus = -1;
  int expected_genus = -1;
  double area_a = 0, area_b = 0;              ///< summed merged-triangle areas at pos_a / pos_b
  double area_error_a = 1, area_error_b = 1;  ///< relative to the areas of d.mesh_a / d.mesh_b
  int missing_vertices_a = -1, missing_vertices_b = -1;
  int flips_2d = -1;            ///< merged triangles inverted or of zero area in their polygon
  double size_ratio = 0;        ///< merged faces / (A faces + B faces), the input meshes' (Decomposition::input_faces_*)
  std::string problem;          ///< first violated invariant, empty when all hold
  bool ok() const { return problem.empty(); }
};

MergedInvariants check_merged(const Decomposition& d, const MergedMesh& m);

}  // namespace polymorph
