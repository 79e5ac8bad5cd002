#pragma once
// Morphing trajectories (the paper's section 6.2): every merged vertex moves on a cubic Bezier
// from its point on A to its point on B. Features take user tangents (Hermite -> control points);
// chain vertices blend their chain's two end features by arc length; interior vertices blend
// their patch's features with Beier-Neely weights (1 / (a + d))^b of shortest-path distance d.
// Per-feature time windows are blended with the same weights; a global easing shapes the speed.
//
// The weights depend only on the merged mesh, so they are computed once (TrajectoryWeights);
// a tangent, timing or easing edit is then one O(n) pass and never touches the overlay.

#include <optional>
#include <span>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/mesh/surface_mesh.h"
#include "polymorph/morph/easing.h"
#include "polymorph/overlay/merged_mesh.h"

namespace polymorph::morph {

/// A user trajectory of one feature: an entry of the feature file's "trajectories" array.
struct FeatureTrajectory {
  int feature = -1;
  std::optional<Vec3> tangent_a{};  ///< Hermite tangent at the A end; default B - A (straight line)
  std::optional<Vec3> tangent_b{};  ///< Hermite tangent at the B end; default B - A
  double start = 0.0;             ///< the feature moves during [start, end] of the morph's time
  double end = 1.0;
};

/// How feature tangents spread to the other vertices.
enum class TangentBlend {
  /// Blend each feature's deviation from its straight line (T - (B - A)) and add it to the
  /// vertex's own straight line: all-default features give straight lines everywhere.
  kOffset,
  /// The paper's way: blend the tangent vectors themselves (straight features can still give
  /// curved trajectories elsewhere).
  kAbsolute,
};

/// Beier-Neely falloff of interior weights: w = (1 / (a + d))^b.
struct WeightOptions {
  double a = 0.0;  ///< offset in length units; <= 0 picks the mean merged edge length
  double b = 2.0;  ///< exponent (> 0)
  int threads = 2;  ///< thread budget for the per-patch interior weights (results do not depend on it)
};

struct TrajectorySettings {
  std::vector<FeatureTrajectory> features{};  ///< features without an entry: straight over [0, 1]
  Easing easing{};                          ///< global timing curve
  TangentBlend blend = TangentBlend::kOffset;
};

/// Per merged vertex, convex weights over feature indices (compressed rows; weights sum to 1).
/// A vertex with an empty row (no feature reachable in its patch) moves straight over [0, 1].
struct TrajectoryWeights {
  std::vector<size_t> offsets;   ///< #V+1 row starts into `features` / `weights`
  std::vector<int> features;     ///< feature index per entry
  std::vector<double> weights;   ///< weight per entry
  std::vector<int> feature_vertex;  ///< merged vertex of each feature (-1 when absent)
  double falloff_a = 0.0;        ///< the Beier-Neely a actually used

  size_t n_vertices() const { return offsets.empty() ? 0 : offsets.size() - 1; }
  std::span<const int> row_features(size_t v) const {
    return {features.data() + offsets[v], offsets[v + 1] - offsets[v]};
  }
  std::span<const double> row_weights(size_t v) const {
    return {weights.data() + offsets[v], offsets[v + 1] - offsets[v]};
  }
};

/// Control points and time windows of every merged vertex (#V entries each).
struct Trajectories {
  std::vector<Vec3> p0, p1, p2, p3;  ///< Bezier control points; p0 on A, p3 on B
  std::vector<double> start, end;    ///< time window per vertex, 0 <= start < end <= 1
  Easing easing;

  size_t size() const { return p0.size(); }
  /// True when every vertex has the same time window (then t(time) is the same for all and the
  /// three Bezier morph targets of the glTF export are exact).
  bool uniform_timing(double tol = 1e-12) const;
  /// Bezier parameter of vertex v at morph time `time` in [0, 1]:
  /// easing(clamp((time - start) / (end - start))).
  double parameter(size_t v, double time) const;
  /// The Bezier of v at parameter t (not time).
  Vec3 point(size_t v, double t) const;
  Vec3 position(size_t v, double time) const { return point(v, parameter(v, time)); }
  /// All vertex positions at morph time `time`.
  std::vector<Vec3> positions(double time) const;
};

/// Straight lines from pos_a to pos_b, linear timing over [0, 1].
Trajectories straight_trajectories(const MergedMesh& mesh);

/// Precomputes per-vertex feature weights: arc length on chains, Beier-Neely on patch interiors
/// (Dijkstra per patch from each of its features, restricted to the patch, on edge lengths
/// averaged over the A and B positions). \throw Error kInvalidArgument for inconsistent arrays.
TrajectoryWeights compute_trajectory_weights(const MergedMesh& mesh, const WeightOptions& opt = {});

/// Trajectories from precomputed weights: O(#V + #weights), no mesh traversal.
/// \throw Error kInvalidTrajectory naming the entry (feature out of range, duplicate, bad window).
Trajectories compute_trajectories(const MergedMesh& mesh, const TrajectoryWeights& weights,
                                  const TrajectorySettings& settings);
/// Convenience: weights and trajectories in one call.
Trajectories compute_trajectories(const MergedMesh& mesh, const TrajectorySettings& settings,
                                  const WeightOptions& opt = {});

/// Reads trajectory settings from a feature-file document:
///   "trajectories": [{"feature": 3, "tangent_a": [x,y,z], "tangent_b": [x,y,z],
///                     "start": 0.0, "end": 1.0}],
///   "options": {"easing": "smoothstep", "tangent_blend": "offset" | "absolute"}
/// Missing keys keep their defaults. `n_features` < 0 skips the range check.
/// \throw Error kInvalidTrajectory naming the field path ("trajectories[2].tangent_a").
TrajectorySettings parse_trajectory_settings(const nlohmann::json& doc, int n_features = -1);
/// Reads "options": {"falloff": {"a": 0.0, "b": 2.0}} (defaults when absent).
WeightOptions parse_weight_options(const nlohmann::json& doc);
/// The settings as the feature file's "trajectories" array (only set tangents are written).
nlohmann::json trajectories_to_json(const TrajectorySettings& settings);

}  // namespace polymorph::morph
