// glTF morph export: the animation reproduces the trajectories at every sample, frame 0 is A and
// the last frame is B, the Khronos validator finds no errors.

#include <gtest/gtest.h>

#include <cmath>

#include "gltf_reader.h"
#include "morph_fixture.h"
#include "polymorph/export/gltf.h"
#include "polymorph/morph/trajectory.h"

namespace polymorph {
namespace {

using test::Glb;

// Positions the glTF plays at animation sample `s`: base + sum_k weight_k target_k (in double).
std::vector<Vec3> played(const Glb& g, int prim, size_t s) {
  const auto& p = g.doc["meshes"][0]["primitives"][static_cast<size_t>(prim)];
  const auto base = g.floats(p["attributes"]["POSITION"].get<int>());
  const auto& sampler = g.doc["animations"][0]["samplers"][0];
  const auto w = g.floats(sampler["output"].get<int>());
  const size_t nt = p["targets"].size();
  std::vector<Vec3> out(base.size());
  for (size_t i = 0; i < base.size(); ++i) out[i] = Vec3(base[i][0], base[i][1], base[i][2]);
  for (size_t k = 0; k < nt; ++k) {
    const auto t = g.floats(p["targets"][k]["POSITION"].get<int>());
    const double wk = w[s * nt + k][0];
    for (size_t i = 0; i < base.size(); ++i) out[i] += wk * Vec3(t[i][0], t[i][1], t[i][2]);
  }
  return out;
}

double max_dist(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, (a[i] - b[i]).norm());
  return d;
}

TEST(ExportGltf, StraightMorphPlaysTheStraightLinesAtEverySample) {
  const auto s = test::sphere_morph(3);
  const auto& m = s.merged;
  exporter::MorphGlbInfo info;
  const std::string glb = exporter::write_morph_glb(m, morph::straight_trajectories(m), {}, &info);
  EXPECT_TRUE(info.bezier);
  EXPECT_EQ(info.targets, 3);
  const Glb g = Glb::parse(glb);
  const auto& prim = g.doc["meshes"][0]["primitives"][0];
  ASSERT_EQ(prim["targets"].size(), 3u);
  EXPECT_EQ(g.indices(prim["indices"].get<int>()).size(), m.faces.size() * 3);
  const auto times = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>());
  ASSERT_GE(times.size(), 2u);
  const auto tr = morph::straight_trajectories(m);
  for (size_t s_i = 0; s_i < times.size(); ++s_i) {
    const double time = times[s_i][0] / 2.0;  // default duration 2 s
    EXPECT_LT(max_dist(played(g, 0, s_i), tr.positions(time)), 1e-5) << "sample " << s_i;
  }
  // Frame 0 is A's surface, the last frame B's.
  const auto first = played(g, 0, 0), last = played(g, 0, times.size() - 1);
  EXPECT_LT(max_dist(first, m.pos_a), 1e-6);
  EXPECT_LT(max_dist(last, m.pos_b), 1e-5);
  EXPECT_LT(test::rel_diff(test::area_at(first, m.faces), test::area_at(m.pos_a, m.faces)), 1e-5);
  EXPECT_LT(test::rel_diff(test::area_at(last, m.faces), test::area_at(m.pos_b, m.faces)), 1e-5);
}

TEST(ExportGltf, CurvedTrajectoriesAreExactAtSamplesWithEasing) {
  const auto s = test::sphere_morph(2);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.easing = morph::Easing::parse("ease-in-out");
  set.features.push_back({.feature = 4, .tangent_a = Vec3(0, 0, 3), .tangent_b = Vec3(1, 0, -2)});
  set.features.push_back({.feature = 0, .tangent_a = Vec3(0, 2, 0), .tangent_b = std::nullopt});
  const auto tr = morph::compute_trajectories(m, set);
  const Glb g = Glb::parse(exporter::write_morph_glb(m, tr, {.samples = 25, .duration = 3.0}));
  const auto times = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>());
  ASSERT_EQ(times.size(), 25u);
  for (size_t i = 0; i < times.size(); ++i)
    EXPECT_LT(max_dist(played(g, 0, i), tr.positions(times[i][0] / 3.0)), 1e-5) << "sample " << i;
  EXPECT_EQ(g.doc["meshes"][0]["extras"]["polymorph"]["mode"], "bezier");
}

TEST(ExportGltf, PerFeatureTimingFallsBackToKeyShapes) {
  const auto s = test::sphere_morph(2);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.features.push_back({.feature = 2, .start = 0.0, .end = 0.5});
  set.features.push_back({.feature = 3, .start = 0.4, .end = 1.0});
  const auto tr = morph::compute_trajectories(m, set);
  ASSERT_FALSE(tr.uniform_timing());
  exporter::MorphGlbInfo info;
  const Glb g = Glb::parse(exporter::write_morph_glb(m, tr, {.keyframes = 9}, &info));
  EXPECT_FALSE(info.bezier);
  EXPECT_EQ(info.targets, 8);
  const auto times = g.floats(g.doc["animations"][0]["samplers"][0]["input"].get<int>());
  ASSERT_EQ(times.size(), 9u);
  for (size_t k = 0; k < 9; ++k)
    EXPECT_LT(max_dist(played(g, 0, k), tr.positions(static_cast<double>(k) / 8.0)), 1e-5) << "key " << k;
  EXPECT_LT(max_dist(played(g, 0, 8), m.pos_b), 1e-5);
}

TEST(ExportGltf, ValidatorFindsNoErrors) {
  const auto s = test::sphere_morph(2);
  const auto& m = s.merged;
  morph::TrajectorySettings set;
  set.features.push_back({.feature = 2, .tangent_a = Vec3(0.5, 0, 0), .start = 0.1, .end = 0.7});
  const auto tr = morph::compute_trajectories(m, set);
  const std::vector<std::pair<std::string, std::string>> files = {
      {"straight", exporter::write_morph_glb(m)},
      {"keyshapes", exporter::write_morph_glb(m, tr, {.keyframes = 6})},
      {"static", exporter::write_static_glb(tr.positions(0.5), m.faces)},
  };
  for (const auto& [name, bytes] : files) {
    const auto report = test::validate_gltf(bytes, name);
    EXPECT_EQ(report["errors"], 0) << name << ": " << report.dump(1);
    EXPECT_EQ(report["warnings"], 0) << name << ": " << report.dump(1);
  }
}

TEST(ExportGltf, ObjFrameHasEveryVertexAndFace) {
  const auto s = test::sphere_morph(1);
  const std::string obj = exporter::write_obj(s.merged.pos_b, s.merged.faces);
  size_t v = 0, f = 0;
  for (size_t pos = 0; pos < obj.size();) {
    const size_t eol = obj.find('\n', pos);
    const std::string line = obj.substr(pos, eol - pos);
    v += line.rfind("v ", 0) == 0;
    f += line.rfind("f ", 0) == 0;
    pos = eol == std::string::npos ? obj.size() : eol + 1;
  }
  EXPECT_EQ(v, s.merged.n_vertices());
  EXPECT_EQ(f, s.merged.n_faces());
}

TEST(ExportGltf, RejectsMismatchedTrajectories) {
  const auto s = test::sphere_morph(1);
  auto tr = morph::straight_trajectories(s.merged);
  tr.p1.pop_back();
  tr.p0.pop_back();
  try {
    exporter::write_morph_glb(s.merged, tr);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
  MergedMesh empty;
  EXPECT_THROW(exporter::write_morph_glb(empty), Error);
}

}  // namespace
}  // namespace polymorph
