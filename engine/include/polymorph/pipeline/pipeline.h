#pragma once
// The whole morph as one call: decomposition -> mapping -> overlay -> trajectories.
// The CLI and the server only parse input, call this and write output.

#include <atomic>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "polymorph/decompose/decomposition.h"
#include "polymorph/overlay/merged_mesh.h"
#include "polymorph/param/patch_map.h"

namespace polymorph::pipeline {

/// Progress: stage name ("decompose", "map", "overlay", "trajectories", "export") and 0..1.
using ProgressFn = std::function<void(const std::string& stage, double fraction)>;
/// Called when one patch's merged mesh is ready (the server streams it).
using PatchDoneFn = std::function<void(int patch, const MergedMesh& merged_so_far)>;

struct RunOptions {
  ProgressFn on_progress;
  PatchDoneFn on_patch_done;
  const std::atomic<bool>* cancel = nullptr;  ///< checked between stages and patches: kCanceled
};

}  // namespace polymorph::pipeline
