#pragma once
// Alignment of the two maps of a patch pair before the overlay.
//
// The A and B maps of a patch are two unrelated convex-combination maps; overlaying them gives
// about (2/pi) L_A L_B / S edge crossings (Buffon), a merged mesh of 4-8x the input size. Any
// bijective map is a valid correspondence, so the stage below makes the two maps related:
//  1. align_chain_parameters (before mapping): chain vertices of A and B with nearby
//     parameters get one common parameter, so they are one border point in both patches.
//  2. align_patch (after mapping, per patch): interior A vertices are moved onto nearby
//     interior B vertices (or both to their midpoint), closest pairs first; relaxation sweeps
//     let the unmatched vertices follow and matching runs again. An aligned pair becomes one
//     merged "both" vertex, and an A edge and a B edge whose ends are aligned pairs coincide
//     exactly (a collinear overlap, no crossing).
//  3. Vertices left over go exactly onto a nearby edge of the other map (the overlay splits the
//     edge there instead of crossing it next to the vertex), and a crossing-count refinement
//     moves a vertex onto a nearby vertex or edge of the other map when that lowers the exact
//     number of crossings of its edges.
// Every move is validated with the exact orientation predicate on all triangles around the
// moved vertex and the polygon boundary never moves in step 2-3, so each map stays a bijection
// onto the polygon. Aligned points are exact doubles on the overlay's snapping grid
// (OverlayOptions::snap_bits); interior points sit on a 16x coarser grid so that the
// 1/16-steps of an edge between them are on the overlay's grid and exactly on the edge.
//
// Measured (merged faces / input faces, area mapping, octahedral nets; --align none ->
// vertices): spot/blub dec300 5.40 -> 3.55, dec600 6.22 -> 4.39, spot/fish low 8.02 -> 5.89,
// sphere/fish 4.75 -> 2.39, bunny/penguin 6.99 -> 4.64, 2 x 200k blobs 4.38 -> 0.95,
// igloo/house 3.87 -> 1.30. Area distortion of the maps grows (e.g. 0.68 -> 0.81 on spot/blub
// dec300, 0.09 -> 0.31 on the blobs): vertices move by up to rho edge lengths. Decimated
// meshes keep long slivers in different directions in the two maps, and their patches differ
// in density: crossings between such edge families are not removed by moving vertices by less
// than an edge length.

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/decompose/decomposition.h"
#include "polymorph/param/map_patches.h"
#include "polymorph/param/patch_map.h"

namespace polymorph {

enum class AlignMethod {
  kNone,      ///< the maps are overlaid as mapped
  kVertices,  ///< interior vertices of A and B are moved onto common points (default)
};

/// "none", "vertices". \throw Error kInvalidArgument for other names.
AlignMethod parse_align_method(std::string_view name);
std::string_view align_method_name(AlignMethod m);

struct AlignOptions {
  AlignMethod method = AlignMethod::kVertices;
  /// A pair (A vertex, B vertex) is a candidate when its distance in the plane is below rho
  /// times the smaller of the two vertices' mean incident 2D edge lengths.
  double rho = 0.8;
  /// Rounds of relaxation + matching after the first matching pass: the unmatched vertices
  /// follow the moved ones (each by its 2D mean-value weights in the original map, so an
  /// unmoved neighbourhood stays where it was), then unmatched pairs are matched again.
  int sweeps = 2;
  /// Last, unaligned interior vertices closer than rho_edge x their mean incident 2D edge
  /// length to an edge of the other map are moved exactly onto it (at a multiple of 1/16 of
  /// the edge): the overlay splits that edge at the vertex instead of crossing it nearby.
  /// 0 disables it.
  double rho_edge = 0.5;
  /// Before mapping, a chain vertex of A and one of B whose parameters differ by less than
  /// rho_chain x the smaller of their parameter spacings get one common parameter (the
  /// others are re-spread between these anchors, in order): one point on the polygon side in
  /// both patches beside the chain. 0 disables it.
  double rho_chain = 1.0;
  /// Rounds of crossing-count refinement at the end (each over both maps): an unaligned
  /// vertex moves onto a nearby vertex or edge of the other map when that lowers the
  /// crossings of its edges with the other map's edges (counted exactly) minus the vertices
  /// merged. 0 disables it.
  int refine = 1;
  /// Aligned points are multiples of 2^-snap_bits (keep equal to OverlayOptions::snap_bits;
  /// the pipeline sets it from PipelineOptions::overlay).
  int snap_bits = 32;
};

/// What the alignment did to one patch.
struct AlignStats {
  int interior_a = 0, interior_b = 0;  ///< interior vertices of the two maps
  int candidates = 0;    ///< candidate pairs examined
  int matched = 0;       ///< A/B vertex pairs at one common point after the stage
  int already_equal = 0; ///< of these, pairs that were identical before (e.g. a self-merge)
  int moved_a = 0, moved_b = 0;  ///< vertex moves applied (matching and relaxation)
  int rejected = 0;      ///< candidate pairs refused: every target would invert a triangle
  int relaxed = 0;       ///< relaxation moves applied
  int on_edge_a = 0, on_edge_b = 0;  ///< A vertices placed on B edges, B vertices on A edges
  int edge_candidates = 0;           ///< (vertex, edge) pairs examined
  int refined = 0;                   ///< moves of the crossing-count refinement
  double ms = 0;         ///< time of the stage for this patch
  /// matched / min(interior_a, interior_b) (1 when there is no interior vertex).
  double matched_ratio() const;
};

/// What align_chain_parameters did, over all chains.
struct ChainAlignStats {
  int vertices_a = 0, vertices_b = 0;  ///< chain path vertices between knots (not features)
  int matched = 0;                     ///< A/B chain vertex pairs given one parameter
};

/// Aligns the chain parameters of a plan (call between prepare_for_mapping and map_patch; the
/// plan stays valid: parameters strictly increase along every path, knots are unchanged, and
/// both patches beside a chain read the same parameters). A chain whose re-spread parameters
/// would not stay strictly increasing in double precision is left as it was.
ChainAlignStats align_chain_parameters(MappingPlan& plan, const AlignOptions& opt = {});

/// Moves interior vertices of map.a / map.b as described above (the stats of map are left
/// as they were). \pre map.a / map.b triangulate the polygon counter-clockwise.
AlignStats align_maps(PatchMap& map, const AlignOptions& opt = {});

/// align_maps and, when anything moved,
/// recomputes map.stats_a / stats_b (flips, distortions) for the aligned maps on d's meshes.
/// Boundary vertices are never moved. \pre map comes from map_patch(d, ...).
/// \throw Error kMappingFailed naming the patch if an aligned map has a flip (never expected:
///        every move is validated exactly).
AlignStats align_patch(const Decomposition& d, PatchMap& map, const AlignOptions& opt = {});

/// Stats JSON: {"method", "rho", "sweeps", "matched", "matched_ratio", "interior_a",
/// "interior_b", "moved_a", "moved_b", "rejected", "relaxed", "already_equal", "on_edge_a",
/// "on_edge_b", "edge_candidates", "rho_edge", "ms",
/// "patches": [{"patch", "matched", "matched_ratio", ...}]}. Totals sum the patches;
/// matched_ratio = matched / sum of min(interior_a, interior_b).
/// "chains": {"vertices_a", "vertices_b", "matched"} from align_chain_parameters.
nlohmann::json align_stats_json(const std::vector<AlignStats>& per_patch, const AlignOptions& opt,
                                const ChainAlignStats& chains = {});

/// Whether alignment may move vertex v of `side` to p: v is interior and every triangle
/// incident to v stays strictly counter-clockwise (exact predicate), with the boundary as
/// mapped and as rounded to the 2^-snap_bits grid. The test alignment applies to every move.
bool align_move_is_valid(const MappedPatchSide& side, int v, const Vec2& p, int snap_bits = 32);

}  // namespace polymorph
