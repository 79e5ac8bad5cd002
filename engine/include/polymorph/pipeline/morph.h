#pragma once
// The whole morph as one call, for every front end (docs/ARCHITECTURE.md, "Pipeline"):
//   MorphRequest (pipeline/morph_request.h) -> pipeline::run -> Morph -> exporters (pipeline/outputs.h).
// run() decomposes, maps, aligns, overlays, checks the merged mesh, then computes the trajectory
// weights, the trajectories and the carried attributes; retrajectory() serves trajectory edits on
// a finished Morph without a new overlay. The CLI and polymorphd only parse input, call these and
// write what the exporters give them.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <memory>

#include "polymorph/morph/arap.h"
#include "polymorph/morph/attributes.h"
#include "polymorph/morph/keyframes.h"
#include "polymorph/morph/interpolation.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/pipeline/morph_request.h"
#include "polymorph/pipeline/pipeline.h"

namespace polymorph::pipeline {

/// A finished morph: the merge stages' result (decomposition, maps, merged mesh, invariants,
/// stats) plus trajectories and attributes.
struct Morph : MorphResult {
  int n_features = 0;
  int threads = 2;  ///< the request's thread budget (PipelineOptions::threads), for later stages and edits
  morph::TrajectorySettings trajectory_settings;
  morph::WeightOptions weight_options;
  morph::TrajectoryWeights weights;   ///< depends only on the merged mesh and weight_options
  morph::Trajectories trajectories;
  morph::InterpolationOptions interpolation;  ///< kept for edits: retrajectory() applies it again
  /// arap: the solved key shapes every output plays (the trajectories then only steer them:
  /// the features' paths, and each vertex's timing), and the factored solver edits reuse.
  std::optional<morph::Keyframes> keyframes;
  std::shared_ptr<const morph::ArapInterpolator> arap;
  std::optional<morph::MorphAttributes> attributes;  ///< when an input has normals, UVs or colors per corner
  std::optional<InputTexture> texture_a, texture_b;
  OutputOptions output;
  /// stats["output"]["textures"]: {"a", "b", "mode": none|shared|crossfade[, "reason"]}
  nlohmann::json textures;
};

/// Payloads of the live stream while the overlay runs: finished patches batched like the final
/// payloads (OutputOptions::draco_batch_points), each encoded with straight-line trajectories and
/// no attributes as soon as its batch closes; `total` is the patch count. Patches still pending
/// when the overlay ends are not previewed (their first payload is the final one).
using PreviewFn = std::function<void(const std::vector<int>& patches, int total, std::string payload)>;

struct MorphRunOptions {
  ProgressFn on_progress;  ///< stages: decompose, map, align, overlay, check, trajectories
  /// How many patches the overlay has finished, and of how many.
  std::function<void(int done, int total)> on_patch_done;
  PreviewFn on_preview;
  const std::atomic<bool>* cancel = nullptr;  ///< checked between stages and patches: kCanceled
};

/// The whole morph. Stats (Morph::stats) are those of MorphResult plus "trajectories",
/// "added_chains", "warnings", "self_intersections" (when asked), "interpolation" (mode; rigid: the
/// pose and the Bezier fit's deviation), "quality" (morph/quality.h) and timings of
/// trajectory_weights, trajectories, interpolation (rigid), quality, attributes.
/// \throw Error for invalid input and from the stages (see run() in pipeline.h); kInternal
///        when the merged mesh breaks an invariant (details: {"stats": the stats so far});
///        kCanceled.
Morph run(const SurfaceMesh& a, const SurfaceMesh& b, const MorphRequest& request, const MorphRunOptions& run = {});

/// New trajectory settings and falloff on a finished morph: recomputes the weights only when the
/// falloff changed, then the trajectories (with Morph::interpolation) and the quality stats.
/// Never touches the overlay.
/// \throw Error kInvalidTrajectory (a feature index past the morph's features); kInvalidArgument
///        when rigid interpolation has fewer than 3 non-collinear features.
void retrajectory(Morph& morph, const morph::TrajectorySettings& settings, const morph::WeightOptions& weights);

}  // namespace polymorph::pipeline
