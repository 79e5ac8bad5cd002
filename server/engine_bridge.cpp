// Calls into the engine: path finder, feature files, decomposition, pipeline, trajectories and
// the glb / Draco exporters.

#include "engine_bridge.h"

#include "polymorph/core/error.h"
#include "polymorph/correspond/suggest.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/pipeline/morph.h"
#include "polymorph/pipeline/outputs.h"
#include "util.h"

namespace polymorph::server {

struct MeshEngineState {
  explicit MeshEngineState(const SurfaceMesh& mesh) : finder(mesh) {}
  PathFinder finder;
};
struct MorphState {
  pipeline::Morph morph;  ///< everything the engine computed; its output options keep the job's batching
};

namespace {

nlohmann::json points_json(const SurfaceMesh& m, const std::vector<Vertex>& path) {
  nlohmann::json pts = nlohmann::json::array();
  for (Vertex v : path) {
    const Vec3& p = m.position(v);
    pts.push_back({p.x(), p.y(), p.z()});
  }
  return pts;
}

nlohmann::json ids_json(const std::vector<Vertex>& path) {
  nlohmann::json ids = nlohmann::json::array();
  for (Vertex v : path) ids.push_back(v.idx());
  return ids;
}
}  // namespace

EngineCaps engine_caps() { return EngineCaps{true, true, true, true, true}; }

nlohmann::json engine_caps_json() {
  EngineCaps c = engine_caps();
  return {{"path", c.path}, {"decompose", c.decompose}, {"morph", c.morph}, {"trajectories", c.trajectories}, {"suggest", c.suggest}};
}

std::shared_ptr<MeshEngineState> make_mesh_engine_state(const SurfaceMesh& mesh) {
  return std::make_shared<MeshEngineState>(mesh);
}

PathAnswer shortest_path(MeshEngineState& state, const SurfaceMesh&, int from, int to) {
  PathResult r = state.finder.shortest_path(from, to);
  if (!r.found())
    throw Error(ErrorCode::kRoutingFailed, "no edge path from vertex " + std::to_string(from) + " to vertex " + std::to_string(to),
                {{"from", from}, {"to", to}});
  PathAnswer out;
  out.length = r.length;
  for (Vertex v : r.vertices) out.vertices.push_back(v.idx());
  return out;
}

void check_features(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features) {
  FeatureSpec spec = parse_features(features);
  resolve_features(spec, a, 'a');
  resolve_features(spec, b, 'b');
}

nlohmann::json decompose(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features,
                         const std::atomic<bool>* cancel) {
  FeatureSpec spec = parse_features(features);
  spec.options.cancel = cancel;
  Decomposition d = polymorph::decompose(a, b, spec);
  nlohmann::json patches = nlohmann::json::array();
  for (const Patch& p : d.patches) {
    nlohmann::json chains = nlohmann::json::array(), reversed = nlohmann::json::array();
    for (const PatchSide& s : p.sides) {
      chains.push_back(s.chain);
      reversed.push_back(s.reversed);
    }
    patches.push_back({{"chains", chains}, {"reversed", reversed}, {"faces_a", p.faces_a.size()}, {"faces_b", p.faces_b.size()}});
  }
  nlohmann::json chains = nlohmann::json::array();
  for (const Chain& c : d.chains)
    chains.push_back({{"from", c.from},
                      {"to", c.to},
                      {"path_a", ids_json(c.path_a)},
                      {"path_b", ids_json(c.path_b)},
                      {"points_a", points_json(d.mesh_a, c.path_a)},
                      {"points_b", points_json(d.mesh_b, c.path_b)},
                      {"added", c.added}});
  nlohmann::json feats = nlohmann::json::array();
  for (size_t i = 0; i < d.feature_a.size() && i < d.feature_b.size(); ++i)
    feats.push_back({{"a", d.feature_a[i].idx()}, {"b", d.feature_b[i].idx()}});
  return {{"patches", patches},
          {"chains", chains},
          {"features", feats},
          {"face_patch_a", d.face_patch_a},
          {"face_patch_b", d.face_patch_b},
          {"genus", d.genus},
          {"warnings", d.warnings}};
}

nlohmann::json suggest(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features, int count, int engine_threads) {
  correspond::SuggestOptions opt;
  opt.count = count;
  if (engine_threads > 0) opt.threads = engine_threads;
  return correspond::suggest(a, b, features, opt);
}

int suggest_default_count() { return correspond::SuggestOptions{}.count; }
int suggest_max_count() { return correspond::kMaxSuggestions; }

namespace {

// The glb and the final Draco payloads of a finished morph, with the engine's output stats.
MorphOutput write_outputs(const pipeline::Morph& m, const MorphCallbacks* cb) {
  const double t0 = steady_ms();
  if (cb && cb->on_progress) cb->on_progress("export", 0.0);
  // A cancel that arrives while the outputs are written still ends the job as canceled.
  auto check_cancel = [cb] {
    if (cb && cb->cancel && cb->cancel->load()) throw Error(ErrorCode::kCanceled, "canceled during export");
  };
  check_cancel();
  MorphOutput out;
  const pipeline::GlbOutput glb = pipeline::write_glb(m);
  out.glb = glb.bytes;
  check_cancel();
  const pipeline::DracoOutput draco = pipeline::encode_draco(m);
  check_cancel();
  for (const auto& e : draco.payloads) out.payloads.push_back({e.patches, e.bytes});
  out.patches_total = static_cast<int>(m.decomposition.patches.size());
  out.stats = m.stats;
  out.stats["output"] = pipeline::output_stats(m, glb, &draco);
  out.stats["timings_ms"]["export"] = steady_ms() - t0;
  if (cb && cb->on_progress) cb->on_progress("export", 1.0);
  return out;
}

// An upload's base color texture (embedded in a glTF), when it has one.
std::optional<pipeline::InputTexture> upload_texture(const std::string& bytes, const std::string& format, char side,
                                                     std::vector<std::string>* warnings) {
  if (bytes.empty() || (format != "glb" && format != "gltf")) return std::nullopt;
  return pipeline::gltf_base_color_texture(bytes, format == "glb", side, warnings);
}

}  // namespace

MorphOutput morph(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features, const MorphCallbacks& cb) {
  // One parse; bad fields (features, trajectories, falloff) fail before the expensive stages.
  pipeline::MorphRequest req = pipeline::parse_morph_request(features);
  req.pipeline.align.method = parse_align_method(cb.align);
  if (cb.engine_threads > 0) req.pipeline.threads = cb.engine_threads;
  req.output.draco_batch_points = cb.batch_points;
  req.texture_a = upload_texture(cb.upload_a, cb.format_a, 'A', &req.warnings);
  req.texture_b = upload_texture(cb.upload_b, cb.format_b, 'B', &req.warnings);

  pipeline::MorphRunOptions run;
  run.cancel = cb.cancel;
  run.on_progress = [&](const std::string& stage, double f) {
    if (cb.on_progress) cb.on_progress(stage, f);
  };
  run.on_patch_done = cb.on_patch_done;
  run.on_preview = cb.on_frame;
  auto st = std::make_shared<MorphState>();
  st->morph = pipeline::run(a, b, req, run);
  MorphOutput out = write_outputs(st->morph, &cb);
  out.state = st;
  return out;
}

MorphOutput retrajectory(MorphState& state, const nlohmann::json& features) {
  pipeline::Morph& m = state.morph;
  pipeline::retrajectory(m, morph::parse_trajectory_settings(features, m.n_features), morph::parse_weight_options(features));
  return write_outputs(m, nullptr);
}

}  // namespace polymorph::server
