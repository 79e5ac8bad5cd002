// Quality stats (morph/quality.h) and rigid interpolation (morph/interpolation.h): on the real
// spot -> blub pair, on spot against a rotated copy of itself, on hand-made feature sets, and
// through the CLI.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <sys/wait.h>

#include <Eigen/Geometry>

#include "fixtures.h"
#include "polymorph/core/error.h"
#include "polymorph/io/load.h"
#include "polymorph/morph/interpolation.h"
#include "polymorph/morph/quality.h"
#include "polymorph/pipeline/morph.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {

const std::string kSpot = "genus0/small/spot_dec300.obj", kBlub = "genus0/small/blub_dec300.obj";

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(shared_data(rel)).mesh; }

nlohmann::json octahedron_features() {
  return nlohmann::json::parse(io::read_file(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"));
}

Eigen::Matrix3d rotation_120() {
  return Eigen::AngleAxisd(2.0 * 3.14159265358979323846 / 3.0, Vec3(0.3, 1.0, 0.2).normalized()).toRotationMatrix();
}

void expect_quality_in_range(const nlohmann::json& q) {
  ASSERT_TRUE(q.is_object());
  const double vmin = q["volume_ratio_min"].get<double>();
  EXPECT_GT(vmin, 0.0);
  EXPECT_LE(vmin, 1.5);
  EXPECT_GE(q["volume_ratio_min_t"].get<double>(), 0.0);
  EXPECT_LE(q["volume_ratio_min_t"].get<double>(), 1.0);
  EXPECT_GE(q["flipped_faces_max"].get<long long>(), 0);
  ASSERT_EQ(q["samples"].get<int>(), 17);
  ASSERT_EQ(q["volume_ratio"].size(), 17u);
  ASSERT_EQ(q["flipped_faces"].size(), 17u);
  EXPECT_NEAR(q["volume_ratio"][0].get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(q["volume_ratio"][16].get<double>(), 1.0, 1e-9);
  EXPECT_EQ(q["flipped_faces"][0].get<int>(), 0);
  EXPECT_EQ(q["flipped_faces"][16].get<int>(), 0);
  EXPECT_GT(q["volume_a"].get<double>(), 0.0);
  EXPECT_GT(q["volume_b"].get<double>(), 0.0);
}

TEST(Quality, RealPairReportsVolumeAndFlips) {
  const SurfaceMesh a = load(kSpot), b = load(kBlub);
  pipeline::MorphRequest req = pipeline::parse_morph_request(octahedron_features());
  pipeline::Morph m = pipeline::run(a, b, req);
  EXPECT_EQ(m.stats["interpolation"]["mode"], "linear");
  expect_quality_in_range(m.stats["quality"]);
  EXPECT_TRUE(m.stats["timings_ms"].contains("quality"));
  EXPECT_TRUE(m.stats["cpu_ms"].contains("quality"));
  // The engine call gives the same numbers, whatever the thread budget.
  const auto one = morph::measure_quality(m.merged.faces, m.trajectories, {17, 1});
  const auto two = morph::measure_quality(m.merged.faces, m.trajectories, {17, 2});
  EXPECT_EQ(morph::to_json(one), m.stats["quality"]);
  EXPECT_EQ(morph::to_json(two), m.stats["quality"]);
  // An edit with rigid interpolation updates the stats.
  const nlohmann::json linear_quality = m.stats["quality"];
  m.interpolation.mode = morph::Interpolation::kRigid;
  pipeline::retrajectory(m, m.trajectory_settings, m.weight_options);
  EXPECT_EQ(m.stats["interpolation"]["mode"], "rigid");
  EXPECT_EQ(m.stats["interpolation"]["features"].get<int>(), 6);
  expect_quality_in_range(m.stats["quality"]);
  EXPECT_NE(m.stats["quality"], linear_quality);
  // Ends stay exact.
  for (size_t v = 0; v < m.merged.n_vertices(); ++v) {
    EXPECT_EQ(m.trajectories.position(v, 0.0), m.merged.pos_a[v]);
    EXPECT_EQ(m.trajectories.position(v, 1.0), m.merged.pos_b[v]);
  }
}

TEST(Quality, RotatedCopyCollapsesLinearlyAndKeepsShapeRigidly) {
  const SurfaceMesh a = load(kSpot);
  SurfaceMesh b = a;
  const Eigen::Matrix3d rot = rotation_120();
  const Vec3 shift(0.4, -0.1, 0.25);
  for (Vec3& p : b.positions()) p = rot * p + shift;
  nlohmann::json doc = octahedron_features();
  for (auto& f : doc["features"]) {
    const Vec3 pa(f["a"][0].get<double>(), f["a"][1].get<double>(), f["a"][2].get<double>());
    const Vec3 pb = rot * pa + shift;
    f["b"] = {pb.x(), pb.y(), pb.z()};
  }
  pipeline::MorphRequest req = pipeline::parse_morph_request(doc);
  const pipeline::Morph linear = pipeline::run(a, b, req);
  expect_quality_in_range(linear.stats["quality"]);
  EXPECT_LT(linear.stats["quality"]["volume_ratio_min"].get<double>(), 0.5);
  req.interpolation.mode = morph::Interpolation::kRigid;
  const pipeline::Morph rigid = pipeline::run(a, b, req);
  expect_quality_in_range(rigid.stats["quality"]);
  EXPECT_GE(rigid.stats["quality"]["volume_ratio_min"].get<double>(), 0.99);
  EXPECT_EQ(rigid.stats["quality"]["flipped_faces_max"].get<int>(), 0);
  EXPECT_NEAR(rigid.stats["interpolation"]["rotation_deg"].get<double>(), 120.0, 1e-6);
  EXPECT_LT(rigid.stats["interpolation"]["rms_residual"].get<double>(), 1e-9);
  EXPECT_LT(rigid.stats["interpolation"]["bezier_relative_deviation"].get<double>(), 0.01);
  RecordProperty("linear_volume_ratio_min", linear.stats["quality"]["volume_ratio_min"].dump());
  RecordProperty("linear_flipped_faces_max", linear.stats["quality"]["flipped_faces_max"].dump());
  RecordProperty("rigid_volume_ratio_min", rigid.stats["quality"]["volume_ratio_min"].dump());
  RecordProperty("rigid_interpolation", rigid.stats["interpolation"].dump());
}

MergedMesh points_mesh(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  MergedMesh m;
  m.pos_a = a;
  m.pos_b = b;
  return m;
}

std::string error_of(const MergedMesh& m, const std::vector<int>& fv) {
  try {
    morph::fit_rigid_pose(m, fv, false);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
    return e.what();
  }
  return "";
}

TEST(Rigid, TooFewOrCollinearFeaturesAreAClearError) {
  const std::vector<Vec3> pts = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0), Vec3(0, 1, 0)};
  const MergedMesh m = points_mesh(pts, pts);
  const std::string two = error_of(m, {0, 1});
  EXPECT_NE(two.find("at least 3 non-collinear features"), std::string::npos) << two;
  EXPECT_NE(two.find("has 2"), std::string::npos) << two;
  const std::string absent = error_of(m, {0, -1, 1});
  EXPECT_NE(absent.find("has 2"), std::string::npos) << absent;
  const std::string collinear = error_of(m, {0, 1, 2});
  EXPECT_NE(collinear.find("the 3 features are collinear"), std::string::npos) << collinear;
  EXPECT_EQ(error_of(m, {0, 1, 3}), "");
}

TEST(Rigid, RecoversPoseAndScaleAndEndsAreExact) {
  const std::vector<Vec3> a = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), Vec3(0.3, 0.4, 0.5)};
  const Eigen::Matrix3d rot = rotation_120();
  std::vector<Vec3> b;
  for (const Vec3& p : a) b.push_back(1.7 * (rot * p) + Vec3(2, 3, 4));
  const MergedMesh m = points_mesh(a, b);
  const auto pose = morph::fit_rigid_pose(m, {0, 1, 2, 3}, true);
  EXPECT_NEAR(pose.scale, 1.7, 1e-12);
  EXPECT_LT((pose.rotation - rot).norm(), 1e-12);
  EXPECT_NEAR(pose.angle_deg(), 120.0, 1e-9);
  const auto unscaled = morph::fit_rigid_pose(m, {0, 1, 2, 3}, false);
  EXPECT_EQ(unscaled.scale, 1.0);
  EXPECT_LT((unscaled.rotation - rot).norm(), 1e-12);
  for (size_t v = 0; v < a.size(); ++v) {
    EXPECT_LT((pose.point(a[v], b[v], 0.0) - a[v]).norm(), 1e-12);
    EXPECT_LT((pose.point(a[v], b[v], 1.0) - b[v]).norm(), 1e-12);
    // Distances to the centroid path scale linearly (no residual here).
    const Vec3 mid = pose.point(a[v], b[v], 0.5);
    const Vec3 c = 0.5 * (pose.centroid_a + pose.centroid_b);
    EXPECT_NEAR((mid - c).norm(), 1.35 * (a[v] - pose.centroid_a).norm(), 1e-12);
  }
  morph::Trajectories tr = morph::straight_trajectories(m);
  const auto fit = morph::make_rigid(m, pose, tr, 2);
  for (size_t v = 0; v < a.size(); ++v) {
    EXPECT_EQ(tr.p0[v], a[v]);
    EXPECT_EQ(tr.p3[v], b[v]);
    EXPECT_LT((tr.point(v, 0.5) - pose.point(a[v], b[v], 0.5)).norm(), 0.05 * (b[v] - a[v]).norm());
  }
  EXPECT_GT(fit.max_deviation, 0.0);
  EXPECT_LT(fit.relative_deviation, 0.02);
}

int exit_code_of(const std::string& cmd) {
  const int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
}

TEST(Rigid, CliRunsAndRejectsBadValues) {
  const std::string dir = ::testing::TempDir();
  const std::string cli = POLYMORPH_CLI;
  const std::string base = cli + " morph " + shared_data(kSpot) + " " + shared_data(kBlub) + " --features " +
                           std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json -o " + dir +
                           "/interp.glb --quiet";
  ASSERT_EQ(exit_code_of(base + " --interpolation rigid --pose-scale --stats " + dir + "/interp_stats.json > /dev/null"), 0);
  const auto st = nlohmann::json::parse(io::read_file(dir + "/interp_stats.json"));
  EXPECT_EQ(st["interpolation"]["mode"], "rigid");
  EXPECT_TRUE(st["interpolation"]["scale_fitted"].get<bool>());
  expect_quality_in_range(st["quality"]);
  const std::string err = dir + "/interp_err.txt";
  EXPECT_EQ(exit_code_of(base + " --interpolation wobbly > /dev/null 2> " + err), 2);
  EXPECT_NE(io::read_file(err).find("--interpolation expects linear, rigid or arap, got 'wobbly'"), std::string::npos);
  EXPECT_EQ(exit_code_of(base + " --pose-scale > /dev/null 2> " + err), 2);
  EXPECT_NE(io::read_file(err).find("--pose-scale needs --interpolation rigid"), std::string::npos);
}

}  // namespace
