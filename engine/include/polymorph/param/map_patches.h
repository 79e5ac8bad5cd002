#pragma once
// Mapping every patch pair of a Decomposition onto one regular polygon (paper section 5.3).
//
// map_patches() is the whole stage: it first refines the meshes inside the Decomposition so
// that every patch can be embedded without degeneracy (extra polygon corners for patches with
// fewer than 3 chains; interior edges and triangles lying along one polygon side are split),
// then maps each patch of A and of B with a convex-combination map and verifies the result
// with an exact orientation test. A map with an inverted or zero-area triangle is never
// returned: it is an Error(kMappingFailed) naming the patch and the mesh.

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/decompose/decomposition.h"
#include "polymorph/param/patch_map.h"

namespace polymorph {

/// Interior weights of the convex-combination map.
enum class MappingMethod {
  kArea,       ///< symmetrized mean-value weights reweighted to reduce area distortion (default)
  kMeanValue,  ///< Floater's mean-value coordinates
  kUniform,    ///< Tutte's barycentric map (all weights 1)
  kHarmonic,   ///< cotangent weights (may be negative: flips are detected and refused)
};

/// "area", "mean_value", "uniform", "harmonic". \throw Error kInvalidArgument for other names.
MappingMethod parse_mapping_method(std::string_view name);
std::string_view mapping_method_name(MappingMethod m);

/// kArea trades merged-mesh size for area preservation: the overlay's crossings grow with the
/// 2D edge lengths of both maps (about (2/pi) L_A L_B / polygon area, Buffon), which Tutte's
/// map keeps shortest; every reweighting iteration lowers the area distortion and lengthens the
/// edges. On the real test pairs 4 iterations give 3-10% fewer crossings than 8, -3% to +12%
/// more than mean-value, and MappingMethod::kUniform 8-15% fewer than 4 iterations.
struct MappingOptions {
  MappingMethod method = MappingMethod::kArea;
  int area_iterations = 4;      ///< maximum reweighting iterations of kArea
  double area_exponent = 0.75;  ///< weight update w *= ratio^exponent (halved when a step fails)
  double area_tolerance = 1e-3; ///< kArea stops when an iteration gains less than this (relative)
};

/// Arc-length parametrization of one chain on both meshes, shared by the two patches beside it.
/// Parameters are forward (0 at chain.from, 1 at chain.to). `knots` are exact parameters that
/// are polygon corners of the patches with fewer than 3 chains; between consecutive knots the
/// parameter is proportional to arc length on each mesh, so a knot has the same parameter on
/// A and on B exactly. (align_chain_parameters in param/align.h may then give chain vertices of
/// A and B one common parameter, re-spreading the others piecewise linearly in order.)
struct ChainParam {
  std::vector<double> knots;               ///< sorted; front 0, back 1
  std::vector<int> knot_index_a, knot_index_b;  ///< index into path_a / path_b per knot
  std::vector<double> t_a, t_b;            ///< parameter per vertex of path_a / path_b
};

/// What the preparation did to the Decomposition and the shared chain parameters.
struct MappingPlan {
  std::vector<ChainParam> chains;
  std::vector<char> patch_uses_knots;  ///< per patch: its chains' knots are polygon corners
  int split_chain_edges = 0;           ///< edges split (on A and B) to place extra corners
  int split_interior_edges = 0;        ///< interior edges joining two vertices of one side
  int split_faces = 0;                 ///< triangles with all corners on one side
};

/// Refines d.mesh_a / d.mesh_b in place (SurfaceMesh::split_edge / split_face) and keeps d
/// consistent: chain paths, patches' face lists and face_patch_* arrays (new faces belong to
/// the patch of the face they were cut from). Call it once per Decomposition.
/// \throw Error kMappingFailed when a patch boundary is not a simple cycle of its chains, or a
///        chain has zero length; kInvalidArgument when d is inconsistent (sizes, handles).
MappingPlan prepare_for_mapping(Decomposition& d);

/// Maps patch `patch` of both meshes. `plan` must come from prepare_for_mapping(d) with no
/// change to d since.
/// \throw Error kMappingFailed naming the patch and mesh when the map is not a bijection
///        (harmonic with negative weights, or a numerical failure of a positive-weight map).
PatchMap map_patch(const Decomposition& d, const MappingPlan& plan, int patch,
                   const MappingOptions& opt = {});

/// prepare_for_mapping(d), then map_patch for every patch, in patch order.
std::vector<PatchMap> map_patches(Decomposition& d, const MappingOptions& opt = {});

/// Distortion and flips of a mapped side against its mesh (also filled by map_patch).
/// flips uses the exact orientation predicate. Triangles of zero 3D area are left out of the
/// area distortion (their log ratio is undefined).
PatchMapStats mapping_stats(const SurfaceMesh& mesh, const MappedPatchSide& side);

/// Recomputes flips and distortions of `stats` for `side` (after its uv changed), keeping what
/// the solver recorded (iterations, started_from_uniform).
void refresh_mapping_stats(const SurfaceMesh& mesh, const MappedPatchSide& side, PatchMapStats& stats);

/// Stats of a whole mapping as JSON:
/// {"method": "area", "flips": 0, "area_distortion": mean over patch sides,
///  "area_distortion_sum": sum over patch sides, "angle_distortion": mean over patch sides,
///  "patches": [{"patch": 0, "sides": 3, "a": {"flips", "area_distortion", "angle_distortion",
///              "iterations", "started_from_uniform", "vertices", "triangles"}, "b": {...}}]}
nlohmann::json mapping_stats_json(const std::vector<PatchMap>& maps, MappingMethod method);

/// Exact sign of the orientation of (p, q, r): +1 counter-clockwise, -1 clockwise, 0 collinear.
int orientation_2d(const Vec2& p, const Vec2& q, const Vec2& r);

}  // namespace polymorph
