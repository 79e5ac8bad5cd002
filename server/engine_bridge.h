#pragma once
// The only place polymorphd calls the morphing engine (features, decompose, pipeline, export).
// Everything here runs on worker threads and throws polymorph::Error.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::server {

/// Which engine parts this build has (reported by /healthz).
struct EngineCaps {
  bool path = false;       ///< shortest-path chain preview
  bool decompose = false;  ///< feature file parsing + routing + patches
  bool morph = false;      ///< the whole pipeline with glb and Draco output
  bool trajectories = false;  ///< trajectory-only recompute
  bool suggest = false;    ///< suggested feature pairs (correspond/suggest.h)
};
EngineCaps engine_caps();
nlohmann::json engine_caps_json();

/// Per-mesh engine state that is worth keeping between requests (the path finder's setup).
struct MeshEngineState;
std::shared_ptr<MeshEngineState> make_mesh_engine_state(const SurfaceMesh& mesh);

struct PathAnswer {
  std::vector<int> vertices;
  double length = 0.0;
};
/// Shortest edge path between two vertex ids. \throw Error kIndexOutOfRange, kRoutingFailed.
PathAnswer shortest_path(MeshEngineState& state, const SurfaceMesh& mesh, int from, int to);

/// Parses and checks a feature file against both meshes (ids in range, points snap).
/// \throw Error kInvalidFeatures naming the field path.
void check_features(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features);

/// Routes the net and cuts the patches; the answer has decomposition.schema.json's shape
/// (without `ms`).
nlohmann::json decompose(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features,
                         const std::atomic<bool>* cancel = nullptr);

/// Suggested feature pairs: the feature file with `count` pairs appended, plus "suggestions" and
/// "alignment" (suggest.schema.json; the same document as `polymorph suggest`).
/// \throw Error kInvalidFeatures naming the field path, kInvalidArgument for a count out of range.
nlohmann::json suggest(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features, int count,
                       int engine_threads);
int suggest_default_count();  ///< what `polymorph suggest` proposes without --count
int suggest_max_count();      ///< the most one call proposes

/// One Draco stream payload (proto/stream-frames.md) and the patches it holds (in patch order).
struct StreamPayload {
  std::vector<int> patches;
  std::string bytes;
};

struct MorphCallbacks {
  std::function<void(const std::string& stage, double fraction)> on_progress;
  /// Patches finished during the overlay, batched by `batch_points`: a preview payload
  /// (straight trajectories, no attributes) and the total patch count. Patches still pending
  /// when the overlay ends are not previewed: their first payload is the final one.
  std::function<void(const std::vector<int>& patches, int total, std::string payload)> on_frame;
  /// How many patches the overlay has finished (previewed or pending).
  std::function<void(int done, int total)> on_patch_done;
  const std::atomic<bool>* cancel = nullptr;
  /// Small patches share one Draco payload while it holds at most this many points (the CLI's
  /// `--draco` rule, exporter::DracoBatcher); a bigger patch is a payload of its own; 0: one
  /// patch per payload. Kept in MorphState, so trajectory updates batch the same way.
  size_t batch_points = 4096;
  /// Alignment of the patch maps before the overlay (param/align.h names: "vertices", "none").
  std::string align = "vertices";
  /// The engine's thread budget for this job (polymorphd --engine-threads); 0: the engine's default.
  int engine_threads = 0;
  /// The uploads' bytes and formats ("glb", "gltf", "obj", ...): a glTF's embedded base color
  /// texture is kept (shared or cross-faded, as `polymorph morph` does). Empty: no texture.
  std::string upload_a, upload_b;
  std::string format_a, format_b;
};

/// Engine state kept after a run so trajectories can be recomputed without the overlay.
struct MorphState;

struct MorphOutput {
  std::string glb;                        ///< result.glb
  /// Final Draco payloads, in patch order, batched like the live stream (same batches)
  std::vector<StreamPayload> payloads;
  int patches_total = 0;
  nlohmann::json stats;                   ///< the engine's stats JSON
  std::shared_ptr<MorphState> state;      ///< for retrajectory (may be null)
};

/// Runs the whole pipeline. \throw Error (kCanceled when `cancel` was set).
MorphOutput morph(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features,
                  const MorphCallbacks& cb);

/// New tangents/timing on a finished morph; never recomputes the overlay.
/// `features` is the job's feature file with the new `trajectories` and merged `options`.
MorphOutput retrajectory(MorphState& state, const nlohmann::json& features);

}  // namespace polymorph::server
