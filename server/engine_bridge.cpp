// Calls into the engine: path finder, feature files, decomposition, pipeline, trajectories and
// the glb / Draco exporters.

#include "engine_bridge.h"

#include "polymorph/core/error.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/export/draco.h"
#include "polymorph/export/gltf.h"
#include "polymorph/morph/attributes.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/pipeline/pipeline.h"
#include "util.h"

namespace polymorph::server {

struct MeshEngineState {
  explicit MeshEngineState(const SurfaceMesh& mesh) : finder(mesh) {}
  PathFinder finder;
};
struct MorphState {
  pipeline::MorphResult result;  ///< decomposition, maps, merged mesh, stats
  morph::WeightOptions weight_options;
  morph::TrajectoryWeights weights;
  morph::MorphAttributes attributes;
  int n_features = 0;
  size_t batch_points = 4096;  ///< stream batching of this job's payloads (MorphCallbacks::batch_points)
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

EngineCaps engine_caps() { return EngineCaps{true, true, true, true}; }

nlohmann::json engine_caps_json() {
  EngineCaps c = engine_caps();
  return {{"path", c.path}, {"decompose", c.decompose}, {"morph", c.morph}, {"trajectories", c.trajectories}};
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

namespace {

/// Trajectories, glb and Draco patches of a finished merge (the stages after the overlay).
MorphOutput finish_morph(MorphState& st, const nlohmann::json& features, const MorphCallbacks* cb) {
  auto progress = [&](const std::string& stage, double f) {
    if (cb && cb->on_progress) cb->on_progress(stage, f);
    if (cb && cb->cancel && cb->cancel->load()) throw Error(ErrorCode::kCanceled, "canceled during " + stage);
  };
  const MergedMesh& merged = st.result.merged;
  double t0 = steady_ms();
  progress("trajectories", 0.0);
  morph::TrajectorySettings settings = morph::parse_trajectory_settings(features, st.n_features);
  morph::WeightOptions wo = morph::parse_weight_options(features);
  if (st.weights.n_vertices() != merged.n_vertices() || wo.a != st.weight_options.a || wo.b != st.weight_options.b) {
    st.weights = morph::compute_trajectory_weights(merged, wo);
    st.weight_options = wo;
  }
  morph::Trajectories traj = morph::compute_trajectories(merged, st.weights, settings);
  progress("trajectories", 1.0);
  const double traj_ms = steady_ms() - t0;
  t0 = steady_ms();
  progress("export", 0.0);
  exporter::MorphGlbOptions glb_opt;
  glb_opt.attributes = st.attributes.size() ? &st.attributes : nullptr;
  MorphOutput out;
  out.glb = exporter::write_morph_glb(merged, traj, glb_opt);
  const int total = static_cast<int>(st.result.decomposition.patches.size());
  exporter::DracoPatchOptions dopt;
  dopt.batch_points = st.batch_points;
  const auto encoded = exporter::encode_draco_patches(merged, traj, dopt, glb_opt.attributes);
  progress("export", 1.0);
  size_t raw = 0, packed = 0, frame_bytes = 0;
  for (const auto& e : encoded) {
    raw += e.raw_bytes;
    packed += e.bytes.size();
    frame_bytes += 24 + e.bytes.size();
    out.payloads.push_back({e.patches, e.bytes});
  }
  out.patches_total = total;
  out.stats = st.result.stats;
  out.stats["timings_ms"]["trajectories"] = traj_ms;
  out.stats["timings_ms"]["export"] = steady_ms() - t0;
  // The same shape as `polymorph morph --draco` stats (output.draco), same raw formula.
  out.stats["output"] = {{"glb_bytes", out.glb.size()},
                         {"draco_bytes", packed},
                         {"draco",
                          {{"bytes", frame_bytes},
                           {"payload_bytes", packed},
                           {"raw_float32_bytes", raw},
                           {"ratio", raw ? static_cast<double>(packed) / static_cast<double>(raw) : 0.0},
                           {"frames", encoded.size()},
                           {"patches", total},
                           {"batch_points", st.batch_points}}}};
  return out;
}

}  // namespace

MorphOutput morph(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features, const MorphCallbacks& cb) {
  FeatureSpec spec = parse_features(features);
  spec.options.cancel = cb.cancel;
  // Bad trajectory entries fail before the expensive stages.
  morph::parse_trajectory_settings(features, static_cast<int>(spec.features.size()));
  morph::parse_weight_options(features);

  const double t0 = steady_ms();
  if (cb.on_progress) cb.on_progress("decompose", 0.0);
  Decomposition d = polymorph::decompose(a, b, spec);
  const double decompose_ms = steady_ms() - t0;
  if (cb.on_progress) cb.on_progress("decompose", 1.0);
  const int total = static_cast<int>(d.patches.size());

  pipeline::RunOptions run;
  run.cancel = cb.cancel;
  run.on_progress = [&](const std::string& stage, double f) {
    if (stage != "decompose" && cb.on_progress) cb.on_progress(stage, f);
  };
  // While the overlay runs, finished patches are batched like the final payloads and each batch
  // streams as soon as it closes, with straight-line trajectories over the final position step
  // (the morph's box is the inputs' box); the final payloads (real trajectories, attributes)
  // follow when everything is done, and the batches still pending then only go out as final.
  auto box_side = [](const SurfaceMesh& m) {
    if (m.n_vertices() == 0) return 0.0;
    Vec3 lo = m.positions()[0], hi = lo;
    for (const Vec3& p : m.positions()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    return (hi - lo).maxCoeff();
  };
  exporter::DracoPatchOptions preview;
  preview.position_range = std::max(box_side(d.mesh_a), box_side(d.mesh_b));
  exporter::DracoBatcher batcher(cb.batch_points);
  int overlaid = 0;
  run.on_patch_done = [&](int patch, const MergedMesh& so_far) {
    ++overlaid;
    if (cb.on_patch_done) cb.on_patch_done(overlaid, total);
    if (!cb.on_frame) return;
    const size_t points = exporter::draco_patch_points(so_far, patch);
    if (points == 0) return;
    auto closed = batcher.add(patch, points);
    if (closed.empty()) return;
    const morph::Trajectories straight = morph::straight_trajectories(so_far);
    for (const auto& batch : closed) cb.on_frame(batch, total, exporter::encode_draco_batch(so_far, straight, batch, preview).bytes);
  };
  auto st = std::make_shared<MorphState>();
  st->n_features = static_cast<int>(spec.features.size());
  st->batch_points = cb.batch_points;
  pipeline::PipelineOptions popt;
  popt.align.method = parse_align_method(cb.align);
  st->result = pipeline::run_decomposed(std::move(d), popt, run);
  nlohmann::json& stats = st->result.stats;
  stats["timings_ms"]["decompose"] = decompose_ms;
  stats["timings_ms"]["total"] = steady_ms() - t0;
  stats["inputs"] = {{"a", {{"vertices", a.n_vertices()}, {"faces", a.n_faces()}}},
                     {"b", {{"vertices", b.n_vertices()}, {"faces", b.n_faces()}}},
                     {"features", spec.features.size()},
                     {"chains", st->result.decomposition.chains.size()}};
  if (!st->result.decomposition.warnings.empty()) stats["warnings"] = st->result.decomposition.warnings;
  if (!st->result.invariants.ok())
    throw Error(ErrorCode::kOverlayFailed, "the merged mesh breaks an invariant: " + st->result.invariants.problem);
  st->attributes = morph::carry_attributes(st->result.merged, st->result.decomposition.mesh_a, st->result.decomposition.mesh_b);
  MorphOutput out = finish_morph(*st, features, &cb);
  out.state = st;
  return out;
}

MorphOutput retrajectory(MorphState& state, const nlohmann::json& features) {
  MorphOutput out = finish_morph(state, features, nullptr);
  return out;
}

}  // namespace polymorph::server
