#pragma once
// The whole morph as one call: decomposition -> mapping -> overlay -> trajectories.
// The CLI and the server only parse input, call this and write output.

#include <atomic>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "polymorph/decompose/decomposition.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/overlay/merged_mesh.h"
#include "polymorph/overlay/overlay.h"
#include "polymorph/param/align.h"
#include "polymorph/param/map_patches.h"
#include "polymorph/param/patch_map.h"

namespace polymorph::pipeline {

/// Progress: stage name ("decompose", "map", "align", "overlay", "trajectories", "export") and 0..1.
using ProgressFn = std::function<void(const std::string& stage, double fraction)>;
/// Called when one patch's merged mesh is ready (the server streams it).
using PatchDoneFn = std::function<void(int patch, const MergedMesh& merged_so_far)>;

struct RunOptions {
  ProgressFn on_progress;
  PatchDoneFn on_patch_done;
  /// Called once the decomposition is known, with its patch count (before any on_patch_done).
  std::function<void(int patches)> on_patch_count;
  const std::atomic<bool>* cancel = nullptr;  ///< checked between stages and patches: kCanceled
};

/// What the morph computes besides the feature net (whose options travel in the FeatureSpec).
struct PipelineOptions {
  MappingOptions mapping;  ///< patch mapping method and its parameters
  AlignOptions align;      ///< alignment of the A and B maps before the overlay (param/align.h)
  OverlayOptions overlay;  ///< input snapping of the overlay
  int threads = 2;         ///< worker threads for the per-patch stages (1: run inline)
  bool check = true;       ///< check the merged-mesh invariants (check_merged) and report them
};

/// Everything a run produced.
struct MorphResult {
  Decomposition decomposition;  ///< refined meshes, routed net, patches
  std::vector<PatchMap> maps;   ///< one per patch
  MergedMesh merged;
  MergedInvariants invariants;  ///< filled when PipelineOptions::check
  /// {"patches", "merged": {"vertices", "faces", "crossings", "flips_2d"}, "size_ratio" (merged
  ///  faces / input faces of A and B), "size_ratio_refined" (/ faces after routing and mapping
  ///  splits), "mapping_splits": {"chain_edges", "interior_edges", "faces"},
  ///  "flips", "area_error_a", "area_error_b", "area_distortion", "angle_distortion",
  ///  "mapping", "align": {...} (align_stats_json), "inputs": {...}, "invariants": {...}, "per_patch": [...],
  ///  "timings_ms": {"decompose", "map", "align", "overlay", "check", "total"},
  ///  "cpu_ms": the same keys, CPU time of the process (all threads) per stage}
  nlohmann::json stats;
};

/// Mapping, overlay and checks on an existing decomposition (the stages after decompose).
/// Patches are mapped and overlaid on `threads` workers; progress, on_patch_done (in patch
/// order, with the merged mesh so far) and cancellation run on the calling thread.
/// 	hrow Error from the stages (kMappingFailed, kOverlayFailed naming the patch), kCanceled.
MorphResult run_decomposed(Decomposition d, const PipelineOptions& options = {}, const RunOptions& run = {});

}  // namespace polymorph::pipeline

namespace polymorph::pipeline {

/// The whole morph: decompose(a, b, spec) -> map -> overlay -> check, with stats.
/// 	hrow Error for invalid input (features, non-homeomorphic meshes, patches that are not
///        disks) and from the later stages; kCanceled.
MorphResult run(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                const PipelineOptions& options = {}, const RunOptions& run = {});

}  // namespace polymorph::pipeline
