// Alignment of the A and B maps before the overlay (param/align.h): the move predicate, exact
// validity of aligned maps on the real pairs, the merged invariants with alignment, a smaller
// merged mesh than without it, and self-merges that stay the mesh.

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <cstdlib>
#include <set>
#include <sys/wait.h>

#include "fixtures.h"
#include "merged_checks.h"
#include "net_cases.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/io/gltf.h"
#include "polymorph/io/load.h"
#include "polymorph/overlay/overlay.h"
#include "polymorph/param/align.h"
#include "polymorph/param/map_patches.h"
#include "polymorph/pipeline/pipeline.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(shared_data(rel)).mesh; }

const auto& kRealPairs = kRealOctahedralPairs;

/// Square polygon (corners 0..3 on the unit circle) with interior vertices 4 = (-0.2, 0) and
/// 5 = (0.2, 0).
MappedPatchSide two_vertex_square() {
  MappedPatchSide s;
  s.uv = {Vec2(1, 0), Vec2(0, 1), Vec2(-1, 0), Vec2(0, -1), Vec2(-0.2, 0), Vec2(0.2, 0)};
  s.triangles = {{0, 1, 5}, {1, 4, 5}, {1, 2, 4}, {2, 3, 4}, {3, 5, 4}, {3, 0, 5}};
  s.boundary = {0, 1, 2, 3};
  s.boundary_side = {0, 1, 2, 3};
  s.boundary_chain_t = {0, 0, 0, 0};
  for (int v = 0; v < 6; ++v) s.vertices.emplace_back(v);
  for (int f = 0; f < 6; ++f) s.faces.emplace_back(f);
  return s;
}

PatchMap square_map(MappedPatchSide a, MappedPatchSide b) {
  PatchMap m;
  m.patch = 0;
  m.corners = {Vec2(1, 0), Vec2(0, 1), Vec2(-1, 0), Vec2(0, -1)};
  for (int k = 0; k < 4; ++k) m.sides.push_back({k, false, 0.0, 1.0});
  m.a = std::move(a);
  m.b = std::move(b);
  return m;
}

int exact_flips(const MappedPatchSide& s) {
  int f = 0;
  for (const auto& t : s.triangles)
    if (orientation_2d(s.uv[static_cast<size_t>(t[0])], s.uv[static_cast<size_t>(t[1])], s.uv[static_cast<size_t>(t[2])]) <= 0) ++f;
  return f;
}


}  // namespace

TEST(Align, ParsesMethodNames) {
  EXPECT_EQ(parse_align_method("none"), AlignMethod::kNone);
  EXPECT_EQ(parse_align_method("vertices"), AlignMethod::kVertices);
  EXPECT_EQ(align_method_name(AlignMethod::kVertices), "vertices");
  EXPECT_EQ(align_method_name(AlignMethod::kNone), "none");
  try {
    parse_align_method("edges");
    FAIL() << "accepted an unknown name";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
}

TEST(Align, MoveThatWouldInvertATriangleIsRejected) {
  const MappedPatchSide s = two_vertex_square();
  ASSERT_EQ(exact_flips(s), 0);
  // Vertex 4 may move around inside its ring...
  EXPECT_TRUE(align_move_is_valid(s, 4, Vec2(-0.5, 0.1)));
  EXPECT_TRUE(align_move_is_valid(s, 4, Vec2(0.1, 0.0)));
  // ...but not past vertex 5: (1, 4, 5) and (3, 5, 4) would turn clockwise.
  EXPECT_FALSE(align_move_is_valid(s, 4, Vec2(0.3, 0.0)));
  // Onto the line through 1 and 5 (exactly collinear, zero area) is refused too.
  EXPECT_FALSE(align_move_is_valid(s, 4, Vec2(0.1, 0.5)));
  EXPECT_TRUE(align_move_is_valid(s, 4, Vec2(0.1, 0.5 - 1e-15)));
  // Boundary vertices never move.
  EXPECT_FALSE(align_move_is_valid(s, 0, Vec2(1, 0)));
  EXPECT_FALSE(align_move_is_valid(s, 9, Vec2(0, 0)));
}

TEST(Align, MatchesNearbyVerticesOntoOneGridPointAndRefusesInvertingMoves) {
  // B: the same square with its interior vertices at (-0.25, 0.02) and (0.6, 0): B's 4 is
  // near A's 4 (aligned); B's 5 is far from everything (left alone).
  MappedPatchSide b = two_vertex_square();
  b.uv[4] = Vec2(-0.25, 0.02);
  b.uv[5] = Vec2(0.6, 0.0);
  PatchMap m = square_map(two_vertex_square(), b);
  AlignOptions opt;
  opt.rho = 0.2;
  const AlignStats st = align_maps(m, opt);
  EXPECT_EQ(st.interior_a, 2);
  EXPECT_EQ(st.interior_b, 2);
  EXPECT_EQ(st.matched, 1);
  EXPECT_EQ(m.a.uv[4], m.b.uv[4]);
  // On the 2^-32 grid: rounding to it changes nothing.
  for (double c : {m.a.uv[4].x(), m.a.uv[4].y()}) EXPECT_EQ(std::ldexp(std::nearbyint(std::ldexp(c, 32)), -32), c);
  EXPECT_EQ(exact_flips(m.a), 0);
  EXPECT_EQ(exact_flips(m.b), 0);
  for (int v = 0; v < 4; ++v) EXPECT_EQ(m.a.uv[static_cast<size_t>(v)], two_vertex_square().uv[static_cast<size_t>(v)]);

  // A pair whose every common point inverts a triangle is refused and left where it was.
  // A: interior a = (0, 0) under the edge p-q at y = 0.01; B: interior b = (0, 0.02) above the
  // edge s-r at y = 0.005 (A mirrored). a -> b crosses p-q, b -> a crosses s-r, and the
  // midpoint (0, 0.01) lies on p-q (zero area).
  MappedPatchSide a2, b2;
  a2.uv = {Vec2(1, 0), Vec2(0, 1), Vec2(-1, 0), Vec2(0, -1), Vec2(0, 0), Vec2(0.3, 0.01), Vec2(-0.3, 0.01)};
  a2.triangles = {{0, 1, 5}, {1, 6, 5}, {1, 2, 6}, {4, 5, 6}, {2, 4, 6}, {2, 3, 4}, {3, 0, 4}, {0, 5, 4}};
  b2.uv = {Vec2(1, 0), Vec2(0, 1), Vec2(-1, 0), Vec2(0, -1), Vec2(0, 0.02), Vec2(0.5, 0.005), Vec2(-0.5, 0.005)};
  b2.triangles = {{0, 5, 3}, {3, 5, 6}, {3, 6, 2}, {4, 6, 5}, {2, 6, 4}, {2, 4, 1}, {1, 4, 0}, {0, 4, 5}};
  for (MappedPatchSide* s : {&a2, &b2}) {
    s->boundary = {0, 1, 2, 3};
    s->boundary_side = {0, 1, 2, 3};
    s->boundary_chain_t = {0, 0, 0, 0};
    for (int v = 0; v < 7; ++v) s->vertices.emplace_back(v);
    for (int f = 0; f < 8; ++f) s->faces.emplace_back(f);
  }
  ASSERT_EQ(exact_flips(a2), 0);
  ASSERT_EQ(exact_flips(b2), 0);
  EXPECT_FALSE(align_move_is_valid(a2, 4, b2.uv[4]));
  EXPECT_FALSE(align_move_is_valid(b2, 4, a2.uv[4]));
  EXPECT_FALSE(align_move_is_valid(a2, 4, Vec2(0, 0.01)));
  PatchMap m2 = square_map(a2, b2);
  AlignOptions opt2;
  opt2.rho = 0.1;  // only (a, b) is a candidate (0.02 apart; the others are >= 0.2 apart)
  opt2.sweeps = 0;
  opt2.rho_edge = 0;  // the vertex-on-edge pass is checked below
  opt2.refine = 0;    // (the refinement may also put a onto an edge of B)
  const AlignStats st2 = align_maps(m2, opt2);
  EXPECT_EQ(st2.candidates, 1);
  EXPECT_EQ(st2.rejected, 1);
  EXPECT_EQ(st2.matched, 0);
  EXPECT_LT((m2.a.uv[4] - Vec2(0, 0)).norm(), 1e-9);  // at most rounded to the grid
  EXPECT_LT((m2.b.uv[4] - Vec2(0, 0.02)).norm(), 1e-9);
  EXPECT_EQ(exact_flips(m2.a), 0);
  EXPECT_EQ(exact_flips(m2.b), 0);

  // With the vertex-on-edge pass, a (0.005 from B's edge s-r) goes exactly onto that edge.
  PatchMap m3 = square_map(a2, b2);
  opt2.rho_edge = 0.5;
  const AlignStats st3 = align_maps(m3, opt2);
  EXPECT_GE(st3.on_edge_a, 1);  // p and q may find B edges too
  EXPECT_EQ(orientation_2d(m3.b.uv[6], m3.b.uv[5], m3.a.uv[4]), 0);
  EXPECT_LT((m3.a.uv[4] - Vec2(0, 0.005)).norm(), 0.1);
  EXPECT_EQ(exact_flips(m3.a), 0);
  EXPECT_EQ(exact_flips(m3.b), 0);
}

TEST(Align, AlignedRealMapsStayExactBijections) {
  for (const auto& pair : kRealPairs) {
    SCOPED_TRACE(pair.first + " <-> " + pair.second);
    const SurfaceMesh a = load(pair.first), b = load(pair.second);
    Decomposition d = decompose(a, b, parse_features(octahedral_net(a, b)));
    std::vector<PatchMap> maps = map_patches(d);
    int matched = 0;
    for (PatchMap& m : maps) {
      const PatchMap before = m;
      const AlignStats st = align_patch(d, m);
      matched += st.matched;
      EXPECT_EQ(exact_flips(m.a), 0) << "patch " << m.patch;
      EXPECT_EQ(exact_flips(m.b), 0) << "patch " << m.patch;
      EXPECT_EQ(m.stats_a.flips, 0);
      EXPECT_EQ(m.stats_b.flips, 0);
      // Reported distortion is that of the aligned map.
      EXPECT_DOUBLE_EQ(m.stats_a.area_distortion, mapping_stats(d.mesh_a, m.a).area_distortion);
      EXPECT_DOUBLE_EQ(m.stats_b.area_distortion, mapping_stats(d.mesh_b, m.b).area_distortion);
      // The boundary never moves; connectivity is untouched.
      for (int v : m.a.boundary) EXPECT_EQ(m.a.uv[static_cast<size_t>(v)], before.a.uv[static_cast<size_t>(v)]);
      for (int v : m.b.boundary) EXPECT_EQ(m.b.uv[static_cast<size_t>(v)], before.b.uv[static_cast<size_t>(v)]);
      EXPECT_EQ(m.a.triangles, before.a.triangles);
      EXPECT_EQ(m.b.triangles, before.b.triangles);
      // Every matched pair is one point: count A points that equal a B interior point.
      std::set<std::pair<double, double>> bpts;
      std::vector<char> bb(m.b.uv.size(), 0);
      for (int v : m.b.boundary) bb[static_cast<size_t>(v)] = 1;
      for (size_t v = 0; v < m.b.uv.size(); ++v)
        if (!bb[v]) bpts.insert({m.b.uv[v].x(), m.b.uv[v].y()});
      std::vector<char> ab(m.a.uv.size(), 0);
      for (int v : m.a.boundary) ab[static_cast<size_t>(v)] = 1;
      int equal = 0;
      for (size_t v = 0; v < m.a.uv.size(); ++v)
        if (!ab[v] && bpts.count({m.a.uv[v].x(), m.a.uv[v].y()})) ++equal;
      EXPECT_EQ(equal, st.matched) << "patch " << m.patch;
    }
    EXPECT_GT(matched, 0);
  }
}

TEST(Align, ChainParametersStayAValidPlan) {
  for (const auto& pair : kRealPairs) {
    SCOPED_TRACE(pair.first + " <-> " + pair.second);
    const SurfaceMesh a = load(pair.first), b = load(pair.second);
    Decomposition d = decompose(a, b, parse_features(octahedral_net(a, b)));
    MappingPlan plan = prepare_for_mapping(d);
    const MappingPlan before = plan;
    const ChainAlignStats st = align_chain_parameters(plan);
    EXPECT_GT(st.matched, 0);
    int shared = 0;
    for (size_t c = 0; c < plan.chains.size(); ++c) {
      const ChainParam &cp = plan.chains[c], &old = before.chains[c];
      ASSERT_EQ(cp.t_a.size(), old.t_a.size());
      ASSERT_EQ(cp.t_b.size(), old.t_b.size());
      EXPECT_EQ(cp.knots, old.knots);
      for (size_t k = 0; k < cp.knots.size(); ++k) {
        EXPECT_EQ(cp.t_a[static_cast<size_t>(cp.knot_index_a[k])], cp.knots[k]);
        EXPECT_EQ(cp.t_b[static_cast<size_t>(cp.knot_index_b[k])], cp.knots[k]);
      }
      for (size_t i = 0; i + 1 < cp.t_a.size(); ++i) EXPECT_LT(cp.t_a[i], cp.t_a[i + 1]) << "chain " << c;
      for (size_t i = 0; i + 1 < cp.t_b.size(); ++i) EXPECT_LT(cp.t_b[i], cp.t_b[i + 1]) << "chain " << c;
      // Matched chain vertices have one parameter (exactly), knots aside.
      std::set<double> tb(cp.t_b.begin(), cp.t_b.end());
      for (double t : cp.t_a) shared += tb.count(t) && !std::count(cp.knots.begin(), cp.knots.end(), t) ? 1 : 0;
      // Nothing moves by more than the parameter spacing.
      for (size_t i = 1; i + 1 < cp.t_a.size(); ++i) EXPECT_LT(std::abs(cp.t_a[i] - old.t_a[i]), old.t_a[i + 1] - old.t_a[i - 1]);
      for (size_t i = 1; i + 1 < cp.t_b.size(); ++i) EXPECT_LT(std::abs(cp.t_b[i] - old.t_b[i]), old.t_b[i + 1] - old.t_b[i - 1]);
    }
    EXPECT_EQ(shared, st.matched);
    // The plan maps: every patch bijective (map_patch verifies it exactly).
    for (int p = 0; p < static_cast<int>(d.patches.size()); ++p) {
      const PatchMap m = map_patch(d, plan, p);
      EXPECT_EQ(exact_flips(m.a) + exact_flips(m.b), 0);
    }
  }
}

TEST(Align, VerticesPlacedOnEdgesAreExactlyOnThem) {
  const SurfaceMesh a = load("genus0/small/spot_dec600.obj"), b = load("genus0/small/blub_dec600.obj");
  Decomposition d = decompose(a, b, parse_features(octahedral_net(a, b)));
  std::vector<PatchMap> maps = map_patches(d);
  int placed = 0, found = 0;
  for (PatchMap& m : maps) {
    const AlignStats st = align_patch(d, m);
    placed += st.on_edge_a + st.on_edge_b;
    // Count interior vertices of one map lying exactly inside an edge of the other, with the
    // other map's border vertices where the overlay puts them (on its 2^-32 grid).
    auto on_edges = [&m](const MappedPatchSide& s, MappedPatchSide t) {
      int prev = -1;
      for (size_t k = 0; k < t.boundary.size(); ++k) {
        t.uv[static_cast<size_t>(t.boundary[k])] =
            overlay_border_point(m, t.boundary_side[k], t.boundary_chain_t[k], t.boundary_side[k] != prev, 32);
        prev = t.boundary_side[k];
      }
      std::vector<char> sb(s.uv.size(), 0);
      for (int v : s.boundary) sb[static_cast<size_t>(v)] = 1;
      int n = 0;
      for (size_t v = 0; v < s.uv.size(); ++v) {
        if (sb[v]) continue;
        const Vec2& p = s.uv[v];
        bool on = false;
        for (const auto& tr : t.triangles)
          for (int k = 0; k < 3 && !on; ++k) {
            const Vec2 &u = t.uv[static_cast<size_t>(tr[static_cast<size_t>(k)])], &w = t.uv[static_cast<size_t>(tr[static_cast<size_t>((k + 1) % 3)])];
            on = orientation_2d(u, w, p) == 0 && (p - u).dot(w - u) > 0 && (p - w).dot(u - w) > 0;
          }
        if (on) {
          ++n;
          // A grid point of the overlay: its rounding does not move it off the edge.
          for (double c : {p.x(), p.y()}) EXPECT_EQ(std::ldexp(std::nearbyint(std::ldexp(c, 32)), -32), c);
        }
      }
      return n;
    };
    found += on_edges(m.a, m.b) + on_edges(m.b, m.a);
    EXPECT_EQ(exact_flips(m.a) + exact_flips(m.b), 0);
  }
  EXPECT_GT(placed, 0);
  EXPECT_GE(found, placed);
}

TEST(Align, RealPairsKeepEveryInvariantAndShrinkTheMergedMesh) {
  for (const auto& pair : kRealPairs) {
    SCOPED_TRACE(pair.first + " <-> " + pair.second);
    const SurfaceMesh a = load(pair.first), b = load(pair.second);
    const FeatureSpec spec = parse_features(octahedral_net(a, b));
    pipeline::PipelineOptions none, aligned;
    none.align.method = AlignMethod::kNone;
    const auto r0 = pipeline::run(a, b, spec, none);
    const auto r1 = pipeline::run(a, b, spec, aligned);
    expect_merged_invariants(r0);
    expect_merged_invariants(r1);
    EXPECT_EQ(r0.stats["align"]["method"], "none");
    EXPECT_EQ(r0.stats["align"]["matched"].get<int>(), 0);
    EXPECT_EQ(r1.stats["align"]["method"], "vertices");
    EXPECT_GT(r1.stats["align"]["matched"].get<int>(), 0);
    EXPECT_GT(r1.stats["align"]["chains"]["matched"].get<int>(), 0);
    EXPECT_GT(r1.stats["align"]["on_edge_a"].get<int>() + r1.stats["align"]["on_edge_b"].get<int>(), 0);
    EXPECT_EQ(r1.stats["align"]["patches"].size(), r1.stats["patches"].get<size_t>());
    const double s0 = r0.stats["size_ratio"].get<double>(), s1 = r1.stats["size_ratio"].get<double>();
    EXPECT_LT(s1, s0);
    EXPECT_LT(r1.stats["merged"]["crossings"].get<long>(), r0.stats["merged"]["crossings"].get<long>());
    RecordProperty(pair.first + "_size_ratio_none", std::to_string(s0));
    RecordProperty(pair.first + "_size_ratio_vertices", std::to_string(s1));
  }
}

TEST(Align, SelfMergeStaysTheMesh) {
  const SurfaceMesh a = load("genus0/small/spot_dec300.obj");
  const auto r = pipeline::run(a, a, parse_features(octahedral_net(a, a)));
  expect_merged_invariants(r);
  EXPECT_EQ(r.stats["merged"]["crossings"].get<int>(), 0);
  EXPECT_EQ(r.merged.n_faces(), r.decomposition.mesh_a.n_faces());
  EXPECT_EQ(r.merged.n_vertices(), r.decomposition.mesh_a.n_vertices());
  for (size_t v = 0; v < r.merged.n_vertices(); ++v) EXPECT_EQ(r.merged.vertex_a[v], r.merged.vertex_b[v]);
  // Every interior vertex was already at its partner: nothing to move, all matched.
  const auto& al = r.stats["align"];
  EXPECT_EQ(al["matched"].get<int>(), al["interior_a"].get<int>());
  EXPECT_EQ(al["already_equal"].get<int>(), al["matched"].get<int>());
}

TEST(Align, CliFlag) {
  const std::string dir = ::testing::TempDir();
  const std::string fa = shared_data("genus0/small/spot_dec300.obj"), fb = shared_data("genus0/small/blub_dec300.obj");
  const std::string features = dir + "/align_features.json", out = dir + "/align_out.glb";
  {
    const SurfaceMesh a = load("genus0/small/spot_dec300.obj"), b = load("genus0/small/blub_dec300.obj");
    io::write_file(features, octahedral_net(a, b).dump());
  }
  const std::string cli = POLYMORPH_CLI;
  auto stats_of = [&](const std::string& flag) {
    const std::string stats = dir + "/align_stats.json";
    const std::string cmd = cli + " morph " + fa + " " + fb + " --features " + features + " -o " + out + " --stats " + stats +
                            " --quiet " + flag + " > /dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return nlohmann::json::parse(io::read_file(stats));
  };
  const auto def = stats_of(""), none = stats_of("--align none"), vert = stats_of("--align vertices");
  EXPECT_EQ(def["align"]["method"], "vertices");
  EXPECT_EQ(none["align"]["method"], "none");
  EXPECT_EQ(def["merged"], vert["merged"]);
  EXPECT_LT(def["size_ratio"].get<double>(), none["size_ratio"].get<double>());
  const int s = std::system((cli + " morph " + fa + " " + fb + " --features " + features + " -o " + out + " --align edges > /dev/null 2>&1").c_str());
  EXPECT_TRUE(WIFEXITED(s));
  EXPECT_EQ(WEXITSTATUS(s), 2);
}
