// The whole morph for every front end (pipeline/morph.h): the merge stages, then trajectories
// and attributes, with the live preview of finished patches.

#include "polymorph/pipeline/morph.h"

#include <algorithm>
#include <optional>

#include "polymorph/export/draco.h"
#include "polymorph/morph/quality.h"
#include "polymorph/morph/self_intersection.h"
#include "polymorph/pipeline/stage_clock.h"

namespace polymorph::pipeline {
namespace {

double box_side(const SurfaceMesh& m) {
  if (m.n_vertices() == 0) return 0.0;
  Vec3 lo = m.positions()[0], hi = lo;
  for (const Vec3& p : m.positions()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).maxCoeff();
}

// Batches finished patches like the final payloads and encodes each closed batch with
// straight-line trajectories over the final position step (the morph's box is the inputs' box).
class Previewer {
 public:
  Previewer(const MorphRunOptions& run, size_t batch_points, double position_range)
      : run_(run), batcher_(batch_points) {
    opt_.position_range = position_range;
  }
  void patch_done(int patch, int total, const MergedMesh& so_far) {
    ++done_;
    if (run_.on_patch_done) run_.on_patch_done(done_, total);
    if (!run_.on_preview) return;
    const size_t points = exporter::draco_patch_points(so_far, patch);
    if (points == 0) return;
    const auto closed = batcher_.add(patch, points);
    if (closed.empty()) return;
    const morph::Trajectories straight = morph::straight_trajectories(so_far);
    for (const auto& batch : closed) run_.on_preview(batch, total, exporter::encode_draco_batch(so_far, straight, batch, opt_).bytes);
  }

 private:
  const MorphRunOptions& run_;
  exporter::DracoBatcher batcher_;
  exporter::DracoPatchOptions opt_;
  int done_ = 0;
};

void check_cancel(const MorphRunOptions& run, const char* stage) {
  if (run.cancel && run.cancel->load()) throw Error(ErrorCode::kCanceled, std::string("canceled during ") + stage);
}

// The merge stages: decompose (with its own progress), then map, align, overlay and check.
void merge(Morph& m, const SurfaceMesh& a, const SurfaceMesh& b, const MorphRequest& req, const MorphRunOptions& run) {
  RunOptions inner;
  inner.on_progress = run.on_progress;
  inner.cancel = run.cancel;
  std::optional<Previewer> preview;
  int total = 0;
  if (run.on_patch_done || run.on_preview) {
    // The decomposition's meshes are not known before run() returns; the preview's position
    // step comes from the inputs, whose box the refined meshes share.
    preview.emplace(run, req.output.draco_batch_points, std::max(box_side(a), box_side(b)));
    inner.on_patch_count = [&](int n) { total = n; };
    inner.on_patch_done = [&](int patch, const MergedMesh& so_far) { preview->patch_done(patch, total, so_far); };
  }
  static_cast<MorphResult&>(m) = pipeline::run(a, b, req.spec, req.pipeline, inner);
}

void carry(Morph& m) {
  const SurfaceMesh& ma = m.decomposition.mesh_a;
  const SurfaceMesh& mb = m.decomposition.mesh_b;
  // Textures: one shared image (equal bytes) lets UVs interpolate; two different images (or one
  // side without) are both kept, with both UV sets, and cross-fade by t.
  const auto& ta = m.texture_a;
  const auto& tb = m.texture_b;
  const bool shared_texture = ta && tb && ta->image.bytes == tb->image.bytes;
  morph::AttributeOptions attr_opt;
  if (!shared_texture) {
    attr_opt.texture_a = ta ? "A:" + ta->name : "";
    attr_opt.texture_b = tb ? "B:" + tb->name : "";
  }
  if (ma.has_corner_normals() || mb.has_corner_normals() || ma.has_corner_uvs() || mb.has_corner_uvs() ||
      ma.has_corner_colors() || mb.has_corner_colors()) {
    const StageClock clock;
    m.attributes = morph::carry_attributes(m.merged, ma, mb, attr_opt);
    clock.record(m.stats, "attributes");
  }
  m.textures = {{"a", ta ? nlohmann::json(ta->name) : nlohmann::json()}, {"b", tb ? nlohmann::json(tb->name) : nlohmann::json()}};
  if (!ta && !tb) {
    m.textures["mode"] = "none";
  } else if (!m.attributes || !m.attributes->has_uvs()) {
    m.textures["mode"] = "none";
    m.textures["reason"] = std::string(ma.has_corner_uvs() ? "B" : "A") + " has no texture coordinates";
    m.stats["warnings"].push_back("textures not used: " + m.textures["reason"].get<std::string>());
  } else {
    m.textures["mode"] = m.attributes->same_texture ? "shared" : "crossfade";
  }
}

// Key shapes an arap morph solves: the output's count when it asks for one, else the default.
int arap_keyframes(const Morph& m) {
  const int k = m.output.keyframes > 0 ? m.output.keyframes : m.interpolation.arap_keyframes;
  if (k < 2 || k > morph::kMaxArapKeyframes)
    throw Error(ErrorCode::kInvalidArgument,
                "arap interpolation takes 2.." + std::to_string(morph::kMaxArapKeyframes) + " keyframes, got " + std::to_string(k),
                {{"field", "keyframes"}});
  return k;
}

// Positions at a morph time: the key shapes of an arap morph, else the trajectories.
std::vector<Vec3> positions_at(const Morph& m, double time) {
  return m.keyframes ? m.keyframes->positions(time) : m.trajectories.positions(time);
}

nlohmann::json added_chains_json(const Decomposition& d) {
  nlohmann::json added = nlohmann::json::array();
  for (size_t i = 0; i < d.chains.size(); ++i)
    if (d.chains[i].added) added.push_back({{"chain", i}, {"from", d.chains[i].from}, {"to", d.chains[i].to}});
  return added;
}

}  // namespace

Morph run(const SurfaceMesh& a, const SurfaceMesh& b, const MorphRequest& req, const MorphRunOptions& run) {
  Morph m;
  m.n_features = static_cast<int>(req.spec.features.size());
  m.threads = req.pipeline.threads;
  m.output = req.output;
  m.texture_a = req.texture_a;
  m.texture_b = req.texture_b;
  m.interpolation = req.interpolation;
  merge(m, a, b, req, run);
  for (const auto& w : req.warnings) m.stats["warnings"].push_back(w);
  if (!m.invariants.ok())
    throw Error(ErrorCode::kInternal, "the merged mesh breaks an invariant: " + m.invariants.problem, {{"stats", m.stats}});
  check_cancel(run, "trajectories");
  if (run.on_progress) run.on_progress("trajectories", 0.0);
  retrajectory(m, req.trajectories, req.weights);
  check_cancel(run, "trajectories");
  carry(m);
  if (req.output.self_intersection_samples > 0) {
    const StageClock clock;
    std::vector<morph::SelfIntersectionResult> si;
    const int samples = req.output.self_intersection_samples;
    for (int k = 0; k < samples; ++k) {
      const double time = samples > 1 ? static_cast<double>(k) / (samples - 1) : 0.0;
      si.push_back(morph::find_self_intersections(positions_at(m, time), m.merged.faces));
      si.back().time = time;
    }
    m.stats["self_intersections"] = morph::self_intersections_json(si);
    clock.record(m.stats, "self_intersections");
  }
  m.stats["added_chains"] = added_chains_json(m.decomposition);
  if (run.on_progress) run.on_progress("trajectories", 1.0);
  return m;
}

void retrajectory(Morph& m, const morph::TrajectorySettings& settings, const morph::WeightOptions& weights) {
  for (const auto& f : settings.features)
    if (f.feature < 0 || f.feature >= m.n_features)
      throw Error(ErrorCode::kInvalidTrajectory, "trajectory for feature " + std::to_string(f.feature) + ": the morph has " +
                                                     std::to_string(m.n_features) + " features",
                  {{"feature", f.feature}});
  if (m.weights.n_vertices() != m.merged.n_vertices() || weights.a != m.weight_options.a || weights.b != m.weight_options.b) {
    const StageClock clock;
    morph::WeightOptions budgeted = weights;
    budgeted.threads = m.threads;
    m.weights = morph::compute_trajectory_weights(m.merged, budgeted);
    clock.record(m.stats, "trajectory_weights");
    m.weight_options = weights;
  }
  const StageClock clock;
  morph::Trajectories trajectories = morph::compute_trajectories(m.merged, m.weights, settings);
  clock.record(m.stats, "trajectories");
  std::optional<morph::RigidFit> rigid;
  std::string no_pose;  // arap without a feature pose: why
  const StageClock interp_clock;
  if (m.interpolation.mode == morph::Interpolation::kRigid) {
    const morph::RigidPose pose = morph::fit_rigid_pose(m.merged, m.weights.feature_vertex, m.interpolation.scale);
    rigid = morph::make_rigid(m.merged, pose, trajectories, m.threads);
  } else if (m.interpolation.mode == morph::Interpolation::kArap) {
    std::optional<morph::RigidPose> pose;
    try {
      pose = morph::fit_rigid_pose(m.merged, m.weights.feature_vertex, m.interpolation.scale);
    } catch (const Error& e) {
      if (e.code() != ErrorCode::kInvalidArgument) throw;
      no_pose = e.what();
    }
    // The pose only splits each face's rotation (which way round); the features are not put on
    // its rigid paths (they follow the solved shape).
    if (pose) rigid = morph::RigidFit{*pose, 0.0, 0.0};
    if (!m.arap)
      m.arap = std::make_shared<const morph::ArapInterpolator>(m.merged, m.weights.feature_vertex, pose ? *pose : morph::RigidPose{},
                                                               m.threads);
    m.keyframes = m.arap->solve(m.merged, trajectories, arap_keyframes(m));
  }
  if (m.interpolation.mode != morph::Interpolation::kArap) m.keyframes.reset(), m.arap.reset();
  if (m.interpolation.mode != morph::Interpolation::kLinear) interp_clock.record(m.stats, "interpolation");
  m.trajectories = std::move(trajectories);
  nlohmann::json interp = morph::interpolation_to_json(m.interpolation, rigid ? &*rigid : nullptr);
  if (m.arap) {
    interp["keyframes"] = m.keyframes->count();
    interp["arap"] = morph::to_json(m.arap->stats());
    if (!rigid) interp["pose"] = "none: " + no_pose;
  }
  m.stats["interpolation"] = std::move(interp);
  {
    const StageClock quality_clock;
    morph::QualityOptions qopt;
    qopt.threads = m.threads;
    if (m.keyframes) {
      qopt.samples = m.keyframes->count();  // exactly the keys
      m.stats["quality"] = morph::to_json(morph::measure_quality(m.merged.faces, m.merged.pos_a, m.merged.pos_b,
                                                                 [&m](double t) { return m.keyframes->positions(t); }, qopt));
    } else {
      m.stats["quality"] = morph::to_json(morph::measure_quality(m.merged.faces, m.trajectories, qopt));
    }
    quality_clock.record(m.stats, "quality");
  }
  m.trajectory_settings = settings;
  m.stats["trajectories"] = {{"entries", settings.features.size()},
                             {"easing", m.trajectories.easing.to_string()},
                             {"uniform_timing", m.trajectories.uniform_timing()}};
}

}  // namespace polymorph::pipeline
