// Trajectories: exact Bezier endpoints, straight default, Hermite control points, weights that
// follow the net, edits that touch only trajectories, monotone easing and timing.

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <set>

#include "morph_fixture.h"
#include "polymorph/morph/attributes.h"
#include "polymorph/morph/easing.h"
#include "polymorph/morph/trajectory.h"

namespace polymorph {
namespace {

using morph::Easing;
using morph::FeatureTrajectory;
using morph::TrajectorySettings;

template <class F>
void expect_code(ErrorCode code, F&& f) {
  try {
    f();
    ADD_FAILURE() << "expected error " << error_code_name(code);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), code) << e.what();
  }
}

// Octant patch p has the features (+-x, +-y, +-z) by its sign bits.
std::set<int> octant_features(int p) {
  return {test::axis_feature(0, p & 1 ? 1 : -1), test::axis_feature(1, p & 2 ? 1 : -1),
          test::axis_feature(2, p & 4 ? 1 : -1)};
}

TEST(Easing, EndpointsAndMonotone) {
  const std::vector<Easing> curves = {Easing{}, Easing::parse("smoothstep"), Easing::parse("ease"),
                                      Easing::parse("ease-in"), Easing::parse("ease-out"),
                                      Easing::parse("cubic-bezier(0.9, 0.0, 0.1, 1.0)"),
                                      Easing::parse("cubic-bezier(1, 1, 0, 0)")};
  for (const auto& e : curves) {
    EXPECT_EQ(e(0.0), 0.0) << e.to_string();
    EXPECT_EQ(e(1.0), 1.0) << e.to_string();
    double prev = 0.0;
    for (int i = 1; i <= 2000; ++i) {
      const double v = e(i / 2000.0);
      EXPECT_GE(v, prev - 1e-12) << e.to_string() << " at " << i;
      prev = v;
    }
    EXPECT_EQ(Easing::parse(e.to_string()), e);
  }
  // CSS ease at x = 0.5 is about 0.8024.
  EXPECT_NEAR(Easing::parse("ease")(0.5), 0.8024033877399112, 1e-6);
  EXPECT_DOUBLE_EQ(Easing::parse("smoothstep")(0.25), 0.15625);
}

TEST(Easing, RejectsBadText) {
  expect_code(ErrorCode::kInvalidTrajectory, [] { Easing::parse("bouncy"); });
  expect_code(ErrorCode::kInvalidTrajectory, [] { Easing::parse("cubic-bezier(0.1, 0.2, 0.3)"); });
  expect_code(ErrorCode::kInvalidTrajectory, [] { Easing::parse("cubic-bezier(0.1, 1.5, 0.3, 1)"); });
  expect_code(ErrorCode::kInvalidTrajectory, [] { Easing::parse("cubic-bezier(a, 0, 1, 1)"); });
}

TEST(Trajectories, DefaultIsStraightWithExactEndpoints) {
  const auto s = test::sphere_morph(3);
  const auto& m = s.merged;
  const auto tr = morph::compute_trajectories(m, TrajectorySettings{});
  ASSERT_EQ(tr.size(), m.n_vertices());
  for (size_t v = 0; v < tr.size(); ++v) {
    EXPECT_LT((tr.p1[v] - (2.0 * m.pos_a[v] + m.pos_b[v]) / 3.0).norm(), 1e-12) << "vertex " << v;
    EXPECT_LT((tr.p2[v] - (m.pos_a[v] + 2.0 * m.pos_b[v]) / 3.0).norm(), 1e-12) << "vertex " << v;
    EXPECT_EQ(tr.start[v], 0.0);
    EXPECT_EQ(tr.end[v], 1.0);
    // On the straight line at every time.
    const Vec3 mid = tr.position(v, 0.37);
    EXPECT_LT((mid - (0.63 * m.pos_a[v] + 0.37 * m.pos_b[v])).norm(), 1e-12);
  }
  const auto first = tr.positions(0.0), last = tr.positions(1.0);
  EXPECT_EQ(first, m.pos_a);  // exact, not approximately
  EXPECT_EQ(last, m.pos_b);
  EXPECT_LT(test::rel_diff(test::area_at(first, m.faces), s.mesh_a.surface_area()), 1e-12);
  EXPECT_LT(test::rel_diff(test::area_at(last, m.faces), s.mesh_b.surface_area()), 1e-12);
}

TEST(Trajectories, WeightsFollowTheNet) {
  const auto s = test::sphere_morph(3);
  const auto& m = s.merged;
  const auto w = morph::compute_trajectory_weights(m);
  ASSERT_EQ(w.n_vertices(), m.n_vertices());
  EXPECT_GT(w.falloff_a, 0.0);
  std::map<int, std::vector<std::pair<double, double>>> chain_points;
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    const auto fs = w.row_features(v);
    const auto ws = w.row_weights(v);
    ASSERT_FALSE(fs.empty()) << "vertex " << v;
    double sum = 0;
    for (double x : ws) {
      EXPECT_GE(x, 0.0);
      sum += x;
    }
    EXPECT_NEAR(sum, 1.0, 1e-12);
    if (m.feature[v] >= 0) {
      ASSERT_EQ(fs.size(), 1u);
      EXPECT_EQ(fs[0], m.feature[v]);
    } else if (m.chain[v] >= 0) {
      const auto ends = m.chain_ends[static_cast<size_t>(m.chain[v])];
      ASSERT_EQ(fs.size(), 2u);
      EXPECT_EQ(std::set<int>(fs.begin(), fs.end()), (std::set<int>{ends[0], ends[1]}));
      // Arc length: the weight of the far end grows along the chain.
      const double w_to = fs[0] == ends[1] ? ws[0] : ws[1];
      chain_points[m.chain[v]].emplace_back(m.chain_t[v], w_to);
    } else {
      const std::set<int> got(fs.begin(), fs.end());
      EXPECT_EQ(got, octant_features(m.patch[v])) << "vertex " << v;
    }
  }
  ASSERT_EQ(chain_points.size(), 12u);
  for (auto& [c, pts] : chain_points) {
    std::sort(pts.begin(), pts.end());
    for (size_t i = 1; i < pts.size(); ++i) EXPECT_GT(pts[i].second, pts[i - 1].second) << "chain " << c;
  }
  // Interior vertex nearer one feature weighs it most.
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    if (m.patch[v] < 0) continue;
    const auto fs = w.row_features(v);
    const auto ws = w.row_weights(v);
    const size_t k_max = static_cast<size_t>(std::max_element(ws.begin(), ws.end()) - ws.begin());
    // nearest feature by straight distance on the sphere (geodesic order matches)
    int nearest = -1;
    double best = 1e9;
    for (int f : fs) {
      const double d = (m.pos_a[static_cast<size_t>(w.feature_vertex[static_cast<size_t>(f)])] - m.pos_a[v]).norm();
      if (d < best - 1e-9) {
        best = d;
        nearest = f;
      }
    }
    const double second = [&] {
      double s2 = 1e9;
      for (int f : fs)
        if (f != nearest)
          s2 = std::min(s2, (m.pos_a[static_cast<size_t>(w.feature_vertex[static_cast<size_t>(f)])] - m.pos_a[v]).norm());
      return s2;
    }();
    if (second - best > 0.2) {
      EXPECT_EQ(fs[k_max], nearest) << "vertex " << v;
    }
  }
}

TEST(Trajectories, ChainWeightsAreArcLength) {
  // B = A scaled: arc length on A and B agree, so the far end's weight is angle / (pi / 2)
  // up to the chord error of the polyline (the sphere's arcs are regular at the midpoints).
  const auto s = test::sphere_morph(4, [](const Vec3& p) -> Vec3 { return 2.0 * p + Vec3(1, 0, 0); });
  const auto& m = s.merged;
  const auto w = morph::compute_trajectory_weights(m);
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    if (m.chain[v] < 0) continue;
    const auto ends = m.chain_ends[static_cast<size_t>(m.chain[v])];
    const auto fs = w.row_features(v);
    const auto ws = w.row_weights(v);
    const double w_to = fs[0] == ends[1] ? ws[0] : ws[1];
    EXPECT_NEAR(w_to, m.chain_t[v] / (M_PI / 2), 0.01) << "vertex " << v;
  }
}

TEST(Trajectories, HermiteControlPointsAtFeatures) {
  const auto s = test::sphere_morph(2);
  const auto& m = s.merged;
  TrajectorySettings set;
  const Vec3 ta(0.2, 3.0, -1.0), tb(-2.0, 0.5, 0.25);
  set.features.push_back({.feature = 4, .tangent_a = ta, .tangent_b = tb});
  const auto w = morph::compute_trajectory_weights(m);
  const auto tr = morph::compute_trajectories(m, w, set);
  const auto v = static_cast<size_t>(w.feature_vertex[4]);
  EXPECT_LT((tr.p1[v] - (m.pos_a[v] + ta / 3.0)).norm(), 1e-12);
  EXPECT_LT((tr.p2[v] - (m.pos_b[v] - tb / 3.0)).norm(), 1e-12);
  // Bezier end tangents are the Hermite tangents: B'(0) = 3 (P1 - P0) = Ta.
  EXPECT_LT((3.0 * (tr.p1[v] - tr.p0[v]) - ta).norm(), 1e-12);
  EXPECT_EQ(tr.point(v, 0.0), m.pos_a[v]);
  EXPECT_EQ(tr.point(v, 1.0), m.pos_b[v]);
  // Only A-side tangent given: the B side stays straight.
  TrajectorySettings half;
  half.features.push_back({.feature = 0, .tangent_a = ta, .tangent_b = std::nullopt});
  const auto tr2 = morph::compute_trajectories(m, w, half);
  const auto v0 = static_cast<size_t>(w.feature_vertex[0]);
  EXPECT_LT((tr2.p2[v0] - (m.pos_a[v0] + 2.0 * m.pos_b[v0]) / 3.0).norm(), 1e-12);
}

TEST(Trajectories, TangentEditChangesOnlyTrajectories) {
  const auto s = test::sphere_morph(3);
  const MergedMesh before = s.merged;
  const auto& m = s.merged;
  const auto w = morph::compute_trajectory_weights(m);
  const auto w_copy = w;
  TrajectorySettings a, b;
  a.features.push_back({.feature = 0, .tangent_a = Vec3(0, 1, 0), .tangent_b = std::nullopt});
  b = a;
  b.features[0].tangent_a = Vec3(0, 0, 4);  // the edit: feature 0 (+x) only
  const auto ta = morph::compute_trajectories(m, w, a);
  const auto tb = morph::compute_trajectories(m, w, b);
  EXPECT_EQ(m.pos_a, before.pos_a);
  EXPECT_EQ(m.pos_b, before.pos_b);
  EXPECT_EQ(m.faces, before.faces);
  EXPECT_EQ(w.weights, w_copy.weights);
  size_t changed = 0;
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    EXPECT_EQ(ta.p0[v], tb.p0[v]);
    EXPECT_EQ(ta.p3[v], tb.p3[v]);
    EXPECT_EQ(ta.p2[v], tb.p2[v]);  // B-side tangents were not edited
    double w0 = 0;
    for (size_t k = w.offsets[v]; k < w.offsets[v + 1]; ++k)
      if (w.features[k] == 0) w0 = w.weights[k];
    if (w0 == 0.0) {
      EXPECT_EQ(ta.p1[v], tb.p1[v]) << "vertex " << v << " does not depend on feature 0";
    } else {
      ++changed;
      // offset blend: p1 moves by w0 * (delta tangent) / 3
      EXPECT_LT(((tb.p1[v] - ta.p1[v]) - w0 * (Vec3(0, 0, 4) - Vec3(0, 1, 0)) / 3.0).norm(), 1e-12);
    }
  }
  EXPECT_GT(changed, 0u);
  EXPECT_LT(changed, m.n_vertices());  // the patches without +x keep their trajectories
  // The weights-once path equals the one-call path.
  const auto direct = morph::compute_trajectories(m, b);
  EXPECT_EQ(direct.p1, tb.p1);
}

TEST(Trajectories, AbsoluteBlendCurvesStraightFeatures) {
  const auto s = test::sphere_morph(3);
  TrajectorySettings set;
  set.blend = morph::TangentBlend::kAbsolute;
  const auto tr = morph::compute_trajectories(s.merged, set);
  double max_dev = 0;
  for (size_t v = 0; v < tr.size(); ++v) {
    const Vec3 straight = (2.0 * tr.p0[v] + tr.p3[v]) / 3.0;
    max_dev = std::max(max_dev, (tr.p1[v] - straight).norm());
    if (s.merged.feature[v] >= 0) {
      EXPECT_LT((tr.p1[v] - straight).norm(), 1e-12);
    }
  }
  EXPECT_GT(max_dev, 1e-3);  // the paper's remark: straight features, curved elsewhere
}

TEST(Trajectories, PerFeatureTimingIsBlendedAndMonotone) {
  const auto s = test::sphere_morph(3);
  const auto& m = s.merged;
  TrajectorySettings set;
  set.easing = Easing::parse("smoothstep");
  set.features.push_back({.feature = 0, .start = 0.0, .end = 0.5});
  set.features.push_back({.feature = 1, .start = 0.5, .end = 1.0});
  const auto w = morph::compute_trajectory_weights(m);
  const auto tr = morph::compute_trajectories(m, w, set);
  EXPECT_FALSE(tr.uniform_timing());
  const auto v0 = static_cast<size_t>(w.feature_vertex[0]), v1 = static_cast<size_t>(w.feature_vertex[1]);
  EXPECT_EQ(tr.start[v0], 0.0);
  EXPECT_EQ(tr.end[v0], 0.5);
  EXPECT_EQ(tr.position(v0, 0.5), m.pos_b[v0]);  // +x has arrived at half time
  EXPECT_EQ(tr.position(v1, 0.5), m.pos_a[v1]);  // -x has not started
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    ASSERT_GE(tr.start[v], 0.0);
    ASSERT_LE(tr.end[v], 1.0);
    ASSERT_LT(tr.start[v], tr.end[v]);
    // blended window = weighted mean of the features' windows
    double st = 0, en = 0;
    for (size_t k = w.offsets[v]; k < w.offsets[v + 1]; ++k) {
      const int f = w.features[k];
      st += w.weights[k] * (f == 1 ? 0.5 : 0.0);
      en += w.weights[k] * (f == 0 ? 0.5 : 1.0);
    }
    EXPECT_NEAR(tr.start[v], st, 1e-12);
    EXPECT_NEAR(tr.end[v], en, 1e-12);
    double prev = -1;
    for (int i = 0; i <= 100; ++i) {
      const double t = tr.parameter(v, i / 100.0);
      EXPECT_GE(t, prev);
      prev = t;
    }
    EXPECT_EQ(tr.parameter(v, 0.0), 0.0);
    EXPECT_EQ(tr.parameter(v, 1.0), 1.0);
  }
  EXPECT_EQ(tr.positions(1.0), m.pos_b);
  EXPECT_EQ(tr.positions(0.0), m.pos_a);
}

TEST(Trajectories, BadSettingsNameTheEntry) {
  const auto s = test::sphere_morph(1);
  const auto& m = s.merged;
  auto run = [&](FeatureTrajectory f) {
    TrajectorySettings set;
    set.features.push_back(f);
    morph::compute_trajectories(m, set);
  };
  expect_code(ErrorCode::kInvalidTrajectory, [&] { run({.feature = 6}); });
  expect_code(ErrorCode::kInvalidTrajectory, [&] { run({.feature = 1, .start = 0.6, .end = 0.4}); });
  expect_code(ErrorCode::kInvalidTrajectory,
              [&] { run({.feature = 1, .tangent_a = Vec3(NAN, 0, 0), .tangent_b = std::nullopt}); });
  TrajectorySettings dup;
  dup.features = {{.feature = 2}, {.feature = 2}};
  expect_code(ErrorCode::kInvalidTrajectory, [&] { morph::compute_trajectories(m, dup); });
  expect_code(ErrorCode::kInvalidTrajectory, [&] { morph::compute_trajectory_weights(m, {.a = 0, .b = -1}); });
  MergedMesh broken = m;
  broken.pos_b.pop_back();
  expect_code(ErrorCode::kInvalidArgument, [&] { morph::compute_trajectory_weights(broken); });
}

TEST(Trajectories, FeatureFileRoundTrip) {
  const auto doc = nlohmann::json::parse(R"J({
    "features": [{"a": 0, "b": 0}, {"a": 1, "b": 1}],
    "trajectories": [{"feature": 1, "tangent_a": [0, 1, 0], "start": 0.2, "end": 0.9},
                     {"feature": 0, "tangent_b": [1, 2, 3]}],
    "options": {"easing": "cubic-bezier(0.42, 0, 0.58, 1)", "tangent_blend": "absolute",
                "falloff": {"a": 0.05, "b": 3}}
  })J");
  const auto set = morph::parse_trajectory_settings(doc, 2);
  ASSERT_EQ(set.features.size(), 2u);
  EXPECT_EQ(set.features[0].feature, 1);
  EXPECT_EQ(*set.features[0].tangent_a, Vec3(0, 1, 0));
  EXPECT_FALSE(set.features[0].tangent_b.has_value());
  EXPECT_EQ(set.features[0].start, 0.2);
  EXPECT_EQ(set.features[1].end, 1.0);
  EXPECT_EQ(set.easing, Easing::cubic_bezier(0.42, 0, 0.58, 1));
  EXPECT_EQ(set.blend, morph::TangentBlend::kAbsolute);
  const auto wo = morph::parse_weight_options(doc);
  EXPECT_EQ(wo.a, 0.05);
  EXPECT_EQ(wo.b, 3.0);
  nlohmann::json again = doc;
  again["trajectories"] = morph::trajectories_to_json(set);
  const auto set2 = morph::parse_trajectory_settings(again, 2);
  EXPECT_EQ(*set2.features[1].tangent_b, Vec3(1, 2, 3));
  EXPECT_EQ(set2.features[0].start, 0.2);

  auto bad = [&](const char* text) {
    try {
      morph::parse_trajectory_settings(nlohmann::json::parse(text), 2);
      ADD_FAILURE() << "accepted " << text;
      return std::string();
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kInvalidTrajectory);
      return std::string(e.what());
    }
  };
  EXPECT_NE(bad(R"({"trajectories": [{"feature": 5}]})").find("trajectories[0].feature"), std::string::npos);
  EXPECT_NE(bad(R"({"trajectories": [{"feature": 0}, {"feature": 1, "tangent_a": [1, 2]}]})").find("trajectories[1].tangent_a"),
            std::string::npos);
  EXPECT_NE(bad(R"({"trajectories": [{"feature": 0, "speed": 2}]})").find("trajectories[0].speed"), std::string::npos);
  EXPECT_NE(bad(R"({"trajectories": [{"feature": 0, "start": 0.9, "end": 0.1}]})").find("trajectories[0]"), std::string::npos);
  EXPECT_NE(bad(R"({"options": {"easing": "wobble"}})").find("wobble"), std::string::npos);
}

}  // namespace
}  // namespace polymorph

namespace polymorph {
namespace {

// A's corner UVs: longitude/latitude with a seam at longitude pi (faces across it wrap);
// B's corner colors: a color per face (so every vertex is a color seam on B).
void add_attributes(test::SphereMorph& s) {
  auto& a = s.mesh_a;
  a.enable_corner_uvs();
  for (size_t f = 0; f < a.n_faces(); ++f) {
    const auto hs = a.halfedges(Face(static_cast<int>(f)));
    std::array<Vec2, 3> uv;
    for (size_t i = 0; i < 3; ++i) {
      const Vec3 p = a.position(a.to_vertex(hs[i]));
      uv[i] = Vec2(std::atan2(p.y(), p.x()) / (2 * M_PI) + 0.5, 0.5 + 0.5 * p.z());
    }
    const double umax = std::max({uv[0].x(), uv[1].x(), uv[2].x()});
    for (auto& t : uv)
      if (umax - t.x() > 0.5) t.x() += 1.0;  // across the seam
    for (size_t i = 0; i < 3; ++i) a.corner_uvs()[static_cast<size_t>(hs[i].idx())] = uv[i];
  }
  auto& b = s.mesh_b;
  b.enable_corner_uvs();
  b.enable_corner_colors();
  for (size_t f = 0; f < b.n_faces(); ++f) {
    const auto hs = b.halfedges(Face(static_cast<int>(f)));
    const Vec4 c((f % 7) / 6.0, (f % 5) / 4.0, (f % 3) / 2.0, 1.0);
    for (size_t i = 0; i < 3; ++i) {
      const Vec3 p = b.position(b.to_vertex(hs[i]));
      b.corner_colors()[static_cast<size_t>(hs[i].idx())] = c;
      b.corner_uvs()[static_cast<size_t>(hs[i].idx())] = Vec2(0.1 * p.x(), 0.1 * p.y());
    }
  }
}

TEST(Attributes, CarriedPerCornerAndEqualToTheInputsAtTheEnds) {
  auto s = test::sphere_morph(2);
  add_attributes(s);
  const auto& m = s.merged;
  for (size_t f = 0; f < m.n_faces(); ++f) {  // the fixture's face ids are the input's
    const auto vs = s.mesh_a.vertices(Face(static_cast<int>(f)));
    ASSERT_EQ((std::set<int>{vs[0].idx(), vs[1].idx(), vs[2].idx()}), (std::set<int>(m.faces[f].begin(), m.faces[f].end())));
  }
  const auto at = morph::carry_attributes(m, s.mesh_a, s.mesh_b, {.texture_a = "a.png", .texture_b = "b.png"});
  EXPECT_FALSE(at.same_texture);
  ASSERT_TRUE(at.has_uvs());
  ASSERT_TRUE(at.has_colors());
  ASSERT_TRUE(at.has_normals());
  EXPECT_GT(at.size(), m.n_vertices());  // seams split
  ASSERT_EQ(at.faces.size(), m.n_faces());
  for (size_t f = 0; f < m.n_faces(); ++f)
    for (size_t k = 0; k < 3; ++k) {
      const auto o = static_cast<size_t>(at.faces[f][k]);
      const int v = m.faces[f][k];
      EXPECT_EQ(at.vertex[o], v);
      const Face F(static_cast<int>(f));
      Halfedge ha, hb;
      for (Halfedge h : s.mesh_a.halfedges(F))
        if (s.mesh_a.to_vertex(h).idx() == v) ha = h;
      for (Halfedge h : s.mesh_b.halfedges(F))
        if (s.mesh_b.to_vertex(h).idx() == v) hb = h;
      ASSERT_TRUE(ha.is_valid() && hb.is_valid());
      // t = 0: A's corner values; t = 1: B's.
      EXPECT_LT((at.uv_a[o] - s.mesh_a.corner_uvs()[static_cast<size_t>(ha.idx())]).norm(), 1e-12);
      EXPECT_LT((at.uv_b[o] - s.mesh_b.corner_uvs()[static_cast<size_t>(hb.idx())]).norm(), 1e-12);
      EXPECT_EQ(at.color(o, 1.0), s.mesh_b.corner_colors()[static_cast<size_t>(hb.idx())]);
      EXPECT_EQ(at.color(o, 0.0), Vec4(1, 1, 1, 1));  // A has no colors: white
      EXPECT_EQ(at.uv(o, 0.0), at.uv_a[o]);
      EXPECT_EQ(at.uv(o, 1.0), at.uv_b[o]);
      EXPECT_LT((at.normal(o, 0.0) - at.normal_a[o]).norm(), 1e-12);
      EXPECT_LT((at.normal(o, 1.0) - at.normal_b[o]).norm(), 1e-12);
    }
  // A's normals without corner normals: the sphere's area-weighted vertex normals ~ radial.
  for (size_t o = 0; o < at.size(); ++o) {
    EXPECT_GT(at.normal_a[o].dot(m.pos_a[static_cast<size_t>(at.vertex[o])].normalized()), 0.99);
    EXPECT_NEAR(at.normal_b[o].norm(), 1.0, 1e-12);
  }
  // Without face_a / face_b the containing faces are found from the surface points: same result.
  MergedMesh bare = m;
  bare.face_a.clear();
  bare.face_b.clear();
  const auto at2 = morph::carry_attributes(bare, s.mesh_a, s.mesh_b, {.texture_a = "a.png", .texture_b = "b.png"});
  EXPECT_EQ(at2.vertex, at.vertex);
  EXPECT_EQ(at2.faces, at.faces);
  EXPECT_EQ(at2.uv_a, at.uv_a);
  EXPECT_EQ(at2.color_b, at.color_b);
}

TEST(Attributes, SameTextureAndNoSeamsKeepOneVertexPerMergedVertex) {
  auto s = test::sphere_morph(2);
  const auto at = morph::carry_attributes(s.merged, s.mesh_a, s.mesh_b, {.colors = true, .uvs = true});
  EXPECT_TRUE(at.same_texture);
  EXPECT_FALSE(at.has_uvs());
  EXPECT_FALSE(at.has_colors());
  EXPECT_EQ(at.size(), s.merged.n_vertices());
  MergedMesh bad = s.merged;
  bad.on_a.pop_back();
  expect_code(ErrorCode::kInvalidArgument, [&] { morph::carry_attributes(bad, s.mesh_a, s.mesh_b); });
}

}  // namespace
}  // namespace polymorph

#include "polymorph/morph/self_intersection.h"

namespace polymorph {
namespace {

TEST(SelfIntersection, CleanSphereAndAFoldThatCrosses) {
  const auto s = test::sphere_morph(3);
  const auto& m = s.merged;
  EXPECT_EQ(morph::find_self_intersections(m.pos_a, m.faces).pairs, 0u);
  EXPECT_EQ(morph::find_self_intersections(m.pos_b, m.faces).pairs, 0u);
  // Push the +x cap through the -x side: the surface must cross itself.
  std::vector<Vec3> folded = m.pos_a;
  for (auto& p : folded)
    if (p.x() > 0.5) p.x() -= 2.2;
  const auto r = morph::find_self_intersections(folded, m.faces);
  EXPECT_GT(r.pairs, 0u);
  ASSERT_FALSE(r.examples.empty());
  // The reported point lies on both triangles' planes.
  const auto& [f, g] = r.examples[0];
  for (int face : {f, g}) {
    const auto& t = m.faces[static_cast<size_t>(face)];
    const Vec3 n = (folded[static_cast<size_t>(t[1])] - folded[static_cast<size_t>(t[0])])
                       .cross(folded[static_cast<size_t>(t[2])] - folded[static_cast<size_t>(t[0])])
                       .normalized();
    EXPECT_NEAR(n.dot(r.points[0] - folded[static_cast<size_t>(t[0])]), 0.0, 1e-9);
  }
  // Over a straight morph of the clean sphere: no crossing at any sample.
  const auto tr = morph::straight_trajectories(m);
  const auto all = morph::check_self_intersections(tr, m.faces, 5);
  ASSERT_EQ(all.size(), 5u);
  for (const auto& x : all) EXPECT_EQ(x.pairs, 0u) << "time " << x.time;
  EXPECT_EQ(morph::self_intersections_json(all).size(), 5u);
  expect_code(ErrorCode::kInvalidArgument, [&] { morph::check_self_intersections(tr, m.faces, 1); });
}

}  // namespace
}  // namespace polymorph
