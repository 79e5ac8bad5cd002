// As-rigid-as-possible interpolation (morph/arap.h) and the key shapes every output plays
// (morph/keyframes.h): on spot -> blub turned around (nose to nose), on spot against twisted
// copies of itself with the identity correspondence, through the glb, the Draco stream (format 3),
// trajectory edits and the CLI.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <sys/wait.h>

#include <Eigen/Geometry>

#include "fixtures.h"
#include "gltf_reader.h"
#include "polymorph/core/error.h"
#include "polymorph/export/draco.h"
#include "polymorph/io/load.h"
#include "polymorph/morph/arap.h"
#include "polymorph/morph/quality.h"
#include "polymorph/pipeline/morph.h"
#include "polymorph/pipeline/outputs.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {

constexpr double kPi = 3.14159265358979323846;
const std::string kSpot = "genus0/small/spot_dec300.obj", kBlub = "genus0/small/blub_dec300.obj";

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(shared_data(rel)).mesh; }

// spot faces -z, blub +z: nose, tail, ears and feet paired across the turn.
pipeline::MorphRequest facing_request(morph::Interpolation mode) {
  pipeline::MorphRequest req = pipeline::parse_morph_request(
      nlohmann::json::parse(io::read_file(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_facing.json")));
  req.interpolation.mode = mode;
  return req;
}

// A "merged mesh" of A with itself warped: the identity correspondence.
MergedMesh self_merge(const SurfaceMesh& a, const std::function<Vec3(const Vec3&)>& warp) {
  MergedMesh m;
  m.pos_a = a.positions();
  for (const Vec3& p : m.pos_a) m.pos_b.push_back(warp(p));
  for (size_t i = 0; i < a.n_faces(); ++i) {
    const auto v = a.vertices(Face(static_cast<int>(i)));
    m.faces.push_back({v[0].idx(), v[1].idx(), v[2].idx()});
  }
  return m;
}

morph::MorphQuality quality_of(const MergedMesh& m, const morph::Keyframes& k) {
  morph::QualityOptions q;
  q.samples = k.count();
  return morph::measure_quality(m.faces, m.pos_a, m.pos_b, [&](double t) { return k.positions(t); }, q);
}

int exit_code_of(const std::string& cmd) {
  const int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

}  // namespace

TEST(Arap, TurnedAroundPairKeepsItsVolumeWhereLinearCollapses) {
  const SurfaceMesh a = load(kSpot), b = load(kBlub);
  const pipeline::Morph linear = pipeline::run(a, b, facing_request(morph::Interpolation::kLinear));
  const pipeline::Morph arap = pipeline::run(a, b, facing_request(morph::Interpolation::kArap));
  ASSERT_TRUE(arap.invariants.ok()) << arap.invariants.problem;
  const double v_linear = linear.stats["quality"]["volume_ratio_min"].get<double>();
  const double v_arap = arap.stats["quality"]["volume_ratio_min"].get<double>();
  EXPECT_LT(v_linear, 0.2) << "the straight-line morph through a half turn collapses";
  EXPECT_GE(v_arap, 0.8);
  // The pose between the features is nearly a half turn about the vertical.
  const auto& interp = arap.stats["interpolation"];
  EXPECT_EQ(interp["mode"], "arap");
  EXPECT_GT(interp["rotation_deg"].get<double>(), 150.0);
  EXPECT_EQ(interp["keyframes"].get<int>(), 17);
  EXPECT_EQ(interp["arap"]["held"].get<size_t>(), 8u);
  EXPECT_EQ(interp["arap"]["faces"].get<size_t>(), arap.merged.n_faces());
  EXPECT_FALSE(interp["arap"]["tangent_solves"].get<bool>());
  // The keys: the ends exactly (float32), the quality stats measured on the keys themselves.
  ASSERT_TRUE(arap.keyframes);
  const morph::Keyframes& k = *arap.keyframes;
  ASSERT_EQ(k.count(), 17);
  for (size_t v = 0; v < arap.merged.n_vertices(); ++v) {
    EXPECT_EQ(k.keys.front()[v], arap.merged.pos_a[v].cast<float>());
    EXPECT_EQ(k.keys.back()[v], arap.merged.pos_b[v].cast<float>());
  }
  const morph::MorphQuality q = quality_of(arap.merged, k);
  EXPECT_NEAR(q.volume_ratio_min, v_arap, 1e-9);
  // frame_positions plays the keys: at a key time it is the key.
  const std::vector<Vec3> mid = pipeline::frame_positions(arap, 0.5);
  for (size_t v = 0; v < mid.size(); v += 97) EXPECT_NEAR((mid[v] - k.keys[8][v].cast<double>()).norm(), 0.0, 1e-6);
}

TEST(Arap, IdentityCorrespondenceTwistIsFlipFreeAndKeepsVolume) {
  // spot twisted about the vertical by 30 + range * height degrees: every triangle turns by up to
  // 150 degrees with the identity correspondence, which ARAP follows without folding.
  const SurfaceMesh a = load(kSpot);
  for (double range : {60.0, 120.0}) {
    const MergedMesh m = self_merge(a, [&](const Vec3& p) {
      const double ang = (range * (p.y() + 0.75) / 1.7 + 30.0) * kPi / 180.0;
      return Vec3(Eigen::AngleAxisd(ang, Vec3::UnitY()) * p);
    });
    const morph::Trajectories tr = morph::straight_trajectories(m);
    const morph::ArapInterpolator arap(m, {0, 10, 20}, morph::RigidPose{}, 2);
    const morph::Keyframes k = arap.solve(m, tr, 17);
    const morph::MorphQuality q = quality_of(m, k);
    EXPECT_EQ(q.flipped_faces_max, 0u) << "range " << range;
    EXPECT_GT(q.volume_ratio_min, 0.99) << "range " << range;
    EXPECT_LT(*std::max_element(q.volume_ratio.begin(), q.volume_ratio.end()), 1.02) << "range " << range;
    EXPECT_NEAR(arap.stats().max_local_angle_deg, range + 30.0, 3.0);
    // Halfway, a triangle has turned by half its angle: compare one face's normal.
    const Vec3 na = (m.pos_a[static_cast<size_t>(m.faces[0][1])] - m.pos_a[static_cast<size_t>(m.faces[0][0])])
                        .cross(m.pos_a[static_cast<size_t>(m.faces[0][2])] - m.pos_a[static_cast<size_t>(m.faces[0][0])]);
    const auto p = k.positions(0.5);
    const Vec3 nh = (p[static_cast<size_t>(m.faces[0][1])] - p[static_cast<size_t>(m.faces[0][0])])
                        .cross(p[static_cast<size_t>(m.faces[0][2])] - p[static_cast<size_t>(m.faces[0][0])]);
    const double y = (m.pos_a[static_cast<size_t>(m.faces[0][0])].y() + 0.75) / 1.7;
    const Vec3 want = Eigen::AngleAxisd(0.5 * (range * y + 30.0) * kPi / 180.0, Vec3::UnitY()) * na;
    EXPECT_GT(nh.normalized().dot(want.normalized()), std::cos(10.0 * kPi / 180.0)) << "range " << range;
  }
}

TEST(Arap, RigidCopyTurnsRigidlyAndNormalsTurnWithIt) {
  const SurfaceMesh a = load(kSpot);
  const Eigen::Matrix3d rot = Eigen::AngleAxisd(2.6, Vec3(0.2, 1.0, 0.1).normalized()).toRotationMatrix();
  const MergedMesh m = self_merge(a, [&](const Vec3& p) { return Vec3(rot * p + Vec3(0.5, 0, 0)); });
  const morph::ArapInterpolator arap(m, {0, 50, 100}, morph::RigidPose{}, 1);
  const morph::Keyframes k = arap.solve(m, morph::straight_trajectories(m), 9);
  ASSERT_EQ(k.count(), 9);
  // Every key is the same shape turned: edge lengths kept.
  for (int key = 1; key < 8; ++key)
    for (size_t f = 0; f < m.n_faces(); f += 7) {
      const auto& t = m.faces[f];
      const double la = (m.pos_a[static_cast<size_t>(t[1])] - m.pos_a[static_cast<size_t>(t[0])]).norm();
      const double lk = (k.keys[static_cast<size_t>(key)][static_cast<size_t>(t[1])] - k.keys[static_cast<size_t>(key)][static_cast<size_t>(t[0])]).norm();
      EXPECT_NEAR(lk, la, 1e-4 * la + 1e-6) << "key " << key << " face " << f;
    }
  // The per-vertex rotation is the turn itself, so keyframe_normal rotates a normal exactly.
  const Vec3 n(0, 0, 1);
  for (size_t v = 0; v < m.n_vertices(); v += 31) {
    EXPECT_NEAR((morph::rotation_of(k.rotation[v]) - rot).norm(), 0.0, 1e-6);
    const Vec3 half = morph::keyframe_normal(n, rot * n, k.rotation[v], 0.5);
    const Vec3 want = Eigen::AngleAxisd(Eigen::AngleAxisd(rot).angle() * 0.5, Eigen::AngleAxisd(rot).axis()) * n;
    EXPECT_NEAR((half - want).norm(), 0.0, 1e-6);
    EXPECT_NEAR((morph::keyframe_normal(n, rot * n, k.rotation[v], 0.0) - n).norm(), 0.0, 1e-12);
    EXPECT_NEAR((morph::keyframe_normal(n, rot * n, k.rotation[v], 1.0) - rot * n).norm(), 0.0, 1e-9);
  }
}

TEST(Arap, OutputsCarryTheKeysAndEditsResolveWithoutANewOverlay) {
  const SurfaceMesh a = load(kSpot), b = load(kBlub);
  pipeline::MorphRequest req = facing_request(morph::Interpolation::kArap);
  req.output.keyframes = 9;
  pipeline::Morph m = pipeline::run(a, b, req);
  ASSERT_EQ(m.keyframes->count(), 9);
  // glb: 8 key-shape targets, each the key's positions.
  const pipeline::GlbOutput glb = pipeline::write_glb(m);
  EXPECT_FALSE(glb.info.bezier);
  EXPECT_EQ(glb.info.targets, 8);
  const Glb g = Glb::parse(glb.bytes);
  const auto& prim = g.doc["meshes"][0]["primitives"][0];
  const auto base = g.floats(prim["attributes"]["POSITION"].get<int>());
  const auto key4 = g.floats(prim["targets"][3]["POSITION"].get<int>());
  ASSERT_EQ(base.size(), key4.size());
  // Without carried attributes output vertex i is merged vertex i.
  ASSERT_EQ(base.size(), m.merged.n_vertices());
  for (size_t v = 0; v < base.size(); v += 13)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(base[v][static_cast<size_t>(c)] + key4[v][static_cast<size_t>(c)], m.keyframes->keys[4][v][c], 1e-5);
  // Draco: format 3 payloads whose keys come back within a position step.
  const pipeline::DracoOutput draco = pipeline::encode_draco(m);
  ASSERT_FALSE(draco.payloads.empty());
  double range = 0.0;
  {
    Vec3 lo = m.merged.pos_a[0], hi = lo, lo_b = m.merged.pos_b[0], hi_b = lo_b;
    for (size_t v = 0; v < m.merged.n_vertices(); ++v) {
      lo = lo.cwiseMin(m.merged.pos_a[v]), hi = hi.cwiseMax(m.merged.pos_a[v]);
      lo_b = lo_b.cwiseMin(m.merged.pos_b[v]), hi_b = hi_b.cwiseMax(m.merged.pos_b[v]);
    }
    range = std::max((hi - lo).maxCoeff(), (hi_b - lo_b).maxCoeff());
  }
  const double step = range / 4095.0;
  size_t checked = 0;
  for (const auto& p : draco.payloads) {
    const auto d = exporter::decode_draco_patch(p.bytes);
    EXPECT_EQ(d.format, 3);
    EXPECT_EQ(d.keyframes, 9);
    EXPECT_EQ(d.attributes.count("control_1_offset"), 0u);
    EXPECT_EQ(d.attributes.count("timing"), 0u);
    ASSERT_EQ(d.attributes.count("key_offsets"), 1u);
    ASSERT_EQ(d.attributes.count("rotation"), 1u);
    const auto &pa = d.attributes.at("position_a"), &pb = d.attributes.at("position_b"), &ko = d.attributes.at("key_offsets");
    const auto& ids = d.attributes.at("vertex_id");
    ASSERT_EQ(ko[0].size(), 21u);  // 3 (K - 2)
    for (size_t i = 0; i < d.points; ++i) {
      const auto v = static_cast<size_t>(ids[i][0]);
      for (int key = 1; key < 8; ++key) {
        const double s = key / 8.0;
        for (int c = 0; c < 3; ++c) {
          const double got = ko[i][static_cast<size_t>(3 * (key - 1) + c)] + (1.0 - s) * pa[i][static_cast<size_t>(c)] + s * pb[i][static_cast<size_t>(c)];
          EXPECT_NEAR(got, m.keyframes->keys[static_cast<size_t>(key)][v][c], 2.0 * step);
        }
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, m.merged.n_vertices() / 2);
  // A tangent on the nose: re-solved with the features held, the overlay untouched.
  const auto faces_before = m.merged.n_faces();
  const morph::Keyframes before = *m.keyframes;
  morph::TrajectorySettings edit = m.trajectory_settings;
  morph::FeatureTrajectory nose;
  nose.feature = 0;
  nose.tangent_a = Vec3(0.0, 3.0, 0.0);
  nose.tangent_b = Vec3(0.0, -3.0, 0.0);
  edit.features.push_back(nose);
  pipeline::retrajectory(m, edit, m.weight_options);
  EXPECT_EQ(m.merged.n_faces(), faces_before);
  EXPECT_TRUE(m.stats["interpolation"]["arap"]["tangent_solves"].get<bool>());
  const int nose_v = m.weights.feature_vertex[0];
  ASSERT_GE(nose_v, 0);
  const auto nv = static_cast<size_t>(nose_v);
  // The nose is lifted halfway by the tangent's offset (3/4 of the Hermite bulge at t = 0.5).
  EXPECT_GT(m.keyframes->keys[4][nv].y() - before.keys[4][nv].y(), 0.5);
  EXPECT_EQ(m.keyframes->keys.front()[nv], before.keys.front()[nv]);
  EXPECT_EQ(m.keyframes->keys.back()[nv], before.keys.back()[nv]);
}

TEST(Arap, FeatureFileOptionsAndBadValues) {
  nlohmann::json doc = nlohmann::json::parse(io::read_file(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_facing.json"));
  doc["options"]["interpolation"] = "arap";
  doc["options"]["keyframes"] = 5;
  doc["options"]["pose_scale"] = true;
  const pipeline::MorphRequest req = pipeline::parse_morph_request(doc);
  EXPECT_EQ(req.interpolation.mode, morph::Interpolation::kArap);
  EXPECT_TRUE(req.interpolation.scale);
  EXPECT_EQ(req.output.keyframes, 5);
  auto error_of = [](const nlohmann::json& d) {
    try {
      pipeline::parse_morph_request(d);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  nlohmann::json bad = doc;
  bad["options"]["interpolation"] = "wobbly";
  EXPECT_NE(error_of(bad).find("options.interpolation"), std::string::npos) << error_of(bad);
  bad = doc;
  bad["options"]["keyframes"] = 65;
  EXPECT_NE(error_of(bad).find("options.keyframes: expected an integer in 2..64"), std::string::npos) << error_of(bad);
  bad = doc;
  bad["options"]["pose_scale"] = "yes";
  EXPECT_NE(error_of(bad).find("options.pose_scale"), std::string::npos) << error_of(bad);
  // Keyframes past 64 for arap given directly: a clear error before any solve.
  const SurfaceMesh a = load(kSpot), b = load(kBlub);
  pipeline::MorphRequest many = facing_request(morph::Interpolation::kArap);
  many.output.keyframes = 100;
  try {
    pipeline::run(a, b, many);
    ADD_FAILURE() << "100 arap keyframes accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    EXPECT_NE(std::string(e.what()).find("2..64 keyframes, got 100"), std::string::npos) << e.what();
  }
}

TEST(Arap, WithoutAPoseTheRotationsAreTakenWholeAndTheEndsStayExact) {
  // The pipeline's arap morph (6 features: a pose), then the same mesh solved with only two held
  // features and no pose (what fewer than 3 features give): the rotations are taken whole.
  const SurfaceMesh a = load(kSpot), b = load(kBlub);
  nlohmann::json doc = nlohmann::json::parse(io::read_file(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"));
  pipeline::MorphRequest req = pipeline::parse_morph_request(doc);
  req.interpolation.mode = morph::Interpolation::kArap;
  const pipeline::Morph m = pipeline::run(a, b, req);
  EXPECT_TRUE(m.keyframes);
  EXPECT_GT(m.stats["quality"]["volume_ratio_min"].get<double>(), 0.5);
  const MergedMesh& mm = m.merged;
  const morph::ArapInterpolator none(mm, {m.weights.feature_vertex[0], m.weights.feature_vertex[1]}, morph::RigidPose{}, 1);
  const morph::Keyframes k = none.solve(mm, m.trajectories, 5);
  ASSERT_EQ(k.count(), 5);
  for (size_t v = 0; v < mm.n_vertices(); v += 11) {
    EXPECT_EQ(k.keys.front()[v], mm.pos_a[v].cast<float>());
    EXPECT_EQ(k.keys.back()[v], mm.pos_b[v].cast<float>());
  }
  EXPECT_GT(quality_of(mm, k).volume_ratio_min, 0.5);
}

TEST(Arap, CliWritesKeysAndRejectsTooMany) {
  const std::string dir = ::testing::TempDir();
  const std::string base = std::string(POLYMORPH_CLI) + " morph " + shared_data(kSpot) + " " + shared_data(kBlub) + " --features " +
                           std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_facing.json -o " + dir + "/arap.glb --quiet";
  ASSERT_EQ(exit_code_of(base + " --interpolation arap --keyframes 7 --draco " + dir + "/arap.drc --stats " + dir +
                         "/arap_stats.json > /dev/null"),
            0);
  const auto st = nlohmann::json::parse(io::read_file(dir + "/arap_stats.json"));
  EXPECT_EQ(st["interpolation"]["mode"], "arap");
  EXPECT_EQ(st["interpolation"]["keyframes"].get<int>(), 7);
  EXPECT_EQ(st["output"]["mode"], "keyshapes");
  EXPECT_EQ(st["output"]["targets"].get<int>(), 6);
  EXPECT_GE(st["quality"]["volume_ratio_min"].get<double>(), 0.8);
  const std::string err = dir + "/arap_err.txt";
  EXPECT_EQ(exit_code_of(base + " --interpolation arap --keyframes 80 > /dev/null 2> " + err), 2);
  EXPECT_NE(io::read_file(err).find("--keyframes with --interpolation arap takes 2..64"), std::string::npos) << io::read_file(err);
}
