// Suggested feature pairs (correspond/suggest.h) on real pairs: human_man -> human_woman (same
// connectivity, so the true partner of vertex i is vertex i), spot -> blub without picked pairs
// (they face opposite ways), torus -> bob (genus 1: suggestions must let net completion succeed),
// and bad input.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>

#include "fixtures.h"
#include "merged_checks.h"
#include "net_cases.h"
#include "polymorph/correspond/suggest.h"
#include "polymorph/io/load.h"
#include "polymorph/pipeline/morph.h"

using namespace polymorph;
using namespace polymorph::test;
namespace cr = polymorph::correspond;

namespace {

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(shared_data(rel)).mesh; }

double diagonal(const SurfaceMesh& m) {
  Vec3 lo = m.positions()[0], hi = lo;
  for (const Vec3& p : m.positions()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  return (hi - lo).norm();
}

/// Euclidean farthest-point sampling of n vertices, from the vertex farthest from vertex 0.
std::vector<int> spread_vertices(const SurfaceMesh& m, int n) {
  std::vector<double> d(m.n_vertices(), 1e300);
  std::vector<int> out;
  size_t cur = 0;
  for (size_t v = 0; v < m.n_vertices(); ++v)
    if ((m.positions()[v] - m.positions()[0]).norm() > (m.positions()[cur] - m.positions()[0]).norm()) cur = v;
  while (static_cast<int>(out.size()) < n) {
    out.push_back(static_cast<int>(cur));
    for (size_t v = 0; v < m.n_vertices(); ++v) d[v] = std::min(d[v], (m.positions()[v] - m.positions()[cur]).norm());
    cur = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
  }
  return out;
}

FeatureSpec identity_pairs(const std::vector<int>& vs) {
  FeatureSpec spec;
  for (int v : vs) {
    FeaturePair p;
    p.a.vertex = v;
    p.b.vertex = v;
    spec.features.push_back(p);
  }
  return spec;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

// Same connectivity: vertex i of the man is vertex i of the woman. From 6 pairs i <-> i, the
// suggested partners must land within 2% of the woman's diagonal of the true partner on average.
TEST(Suggest, HumanPartnersLandNearTheTruePartner) {
  const SurfaceMesh man = load("genus0/medium/human_man.obj"), woman = load("genus0/medium/human_woman.obj");
  ASSERT_EQ(man.n_vertices(), woman.n_vertices());
  const FeatureSpec spec = identity_pairs(spread_vertices(man, 6));
  cr::SuggestOptions opt;
  opt.count = 24;
  const auto t0 = std::chrono::steady_clock::now();
  const cr::SuggestResult r = cr::suggest_pairs(man, woman, spec, opt);
  const double ms = ms_since(t0);
  ASSERT_EQ(static_cast<int>(r.suggestions.size()), opt.count);
  const double diag = diagonal(woman);
  double sum = 0.0, worst = 0.0;
  std::set<int> a_used, b_used;
  for (const FeaturePair& f : spec.features) a_used.insert(f.a.vertex), b_used.insert(f.b.vertex);
  for (const cr::Suggestion& s : r.suggestions) {
    const double e = (woman.position(s.b) - woman.position(s.a)).norm() / diag;  // vertex s.a of B is the true partner
    sum += e;
    worst = std::max(worst, e);
    EXPECT_TRUE(a_used.insert(s.a.idx()).second) << "vertex " << s.a.idx() << " of A suggested twice or used by a feature";
    EXPECT_TRUE(b_used.insert(s.b.idx()).second) << "vertex " << s.b.idx() << " of B suggested twice or used by a feature";
    EXPECT_GE(s.confidence, 0.0);
    EXPECT_LE(s.confidence, 1.0);
  }
  const double mean = sum / static_cast<double>(r.suggestions.size());
  std::printf("human_man -> human_woman, 6 pairs, %d suggestions: mean error %.2f%%, max %.2f%% of the diagonal; %s, rms %.4f, "
              "nonrigid rms %.4f; %.0f ms\n",
              opt.count, 100 * mean, 100 * worst, std::string(cr::alignment_method_name(r.alignment.method)).c_str(), r.alignment.rms,
              r.alignment.nonrigid_rms, ms);
  EXPECT_LT(mean, 0.02);
  EXPECT_EQ(r.alignment.method, cr::AlignmentMethod::kPairs);
}

// Dense version of the human measurement (every 7th vertex), with and without the warp.
TEST(Suggest, DISABLED_HumanDenseError) {
  const SurfaceMesh man = load("genus0/medium/human_man.obj"), woman = load("genus0/medium/human_woman.obj");
  const FeatureSpec spec = identity_pairs(spread_vertices(man, 6));
  std::vector<Vertex> q;
  for (size_t v = 0; v < man.n_vertices(); v += 7) q.push_back(Vertex(static_cast<int>(v)));
  const double diag = diagonal(woman);
  for (int rounds : {0, 2, 4, 6, 8}) {
    cr::SuggestOptions opt;
    opt.nonrigid_rounds = rounds;
    const auto t0 = std::chrono::steady_clock::now();
    const auto parts = cr::map_to_b(man, woman, spec, q, opt);
    const double ms = ms_since(t0);
    std::vector<double> e;
    double conf_good = 0, conf_bad = 0;
    int n_good = 0, n_bad = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      e.push_back((woman.position(parts[i].vertex) - woman.position(q[i])).norm() / diag);
      if (e.back() < 0.02) conf_good += parts[i].confidence, ++n_good;
      else conf_bad += parts[i].confidence, ++n_bad;
    }
    std::vector<double> s = e;
    std::sort(s.begin(), s.end());
    double mean = 0;
    for (double x : e) mean += x;
    mean /= static_cast<double>(e.size());
    std::printf("rounds %d: mean %.2f%% median %.2f%% p90 %.2f%% max %.2f%%; confidence good %.2f bad %.2f (%d bad); %.0f ms\n", rounds,
                100 * mean, 100 * s[s.size() / 2], 100 * s[s.size() * 9 / 10], 100 * s.back(), n_good ? conf_good / n_good : 0,
                n_bad ? conf_bad / n_bad : 0, n_bad, ms);
  }
}

namespace {

/// The vertex of m nearest to p.
Vertex nearest(const SurfaceMesh& m, const Vec3& p) { return nearest_vertex(m, p); }

// Spot's nose and blub's nose (examples/spot_blub_pairs.json gives the axis extremes: spot's
// head is toward -z, blub's toward +z).
const Vec3 kSpotNose(0.197703, 0.312949, -0.674218), kSpotTail(-0.007954, -0.078765, 1.057884);
const Vec3 kBlubNose(0.042146, -0.062063, 1.008149), kBlubTail(-0.007347, 0.380644, -1.934315);

}  // namespace

// No pairs picked: the principal-axes starts + ICP find that blub faces the other way.
TEST(Suggest, SpotBlubWithoutPairsFindsTheTurnedAlignment) {
  const SurfaceMesh spot = load("genus0/small/spot_dec300.obj"), blub = load("genus0/small/blub_dec300.obj");
  cr::Alignment al;
  const Vertex nose = nearest(spot, kSpotNose), tail = nearest(spot, kSpotTail);
  const auto parts = cr::map_to_b(spot, blub, FeatureSpec{}, {nose, tail}, {}, &al);
  const double diag = diagonal(blub);
  const double nose_err = (blub.position(parts[0].vertex) - kBlubNose).norm() / diag;
  const double tail_err = (blub.position(parts[1].vertex) - kBlubTail).norm() / diag;
  const Eigen::AngleAxisd turn(al.rotation);
  std::printf("spot -> blub, no pairs: %s of %d starts, rotation %.1f degrees about (%.2f %.2f %.2f), rms %.4f; nose lands %.1f%%, "
              "tail %.1f%% of the diagonal from blub's; tail lands at z = %.2f\n",
              std::string(cr::alignment_method_name(al.method)).c_str(), al.candidates, al.rotation_degrees, turn.axis().x(),
              turn.axis().y(), turn.axis().z(), al.rms, 100 * nose_err, 100 * tail_err, blub.position(parts[1].vertex).z());
  EXPECT_EQ(al.method, cr::AlignmentMethod::kPrincipalAxes);
  EXPECT_GT(al.rotation_degrees, 135.0);
  EXPECT_LT(nose_err, 0.15);
  // Spot's rump lands on blub's back half (blub's tail fin, much longer than a cow's rump, is beyond it).
  EXPECT_LT(blub.position(parts[1].vertex).z(), 0.0);
}

// Genus 1: from 4 pairs picked by angle round the hole and round the tube, the suggestions cover
// the torus well enough on both sides of the handle that net completion succeeds, and the whole
// morph (feature file = the suggestion document, options.complete_net) is valid.
TEST(Suggest, TorusBobSuggestionsCompleteTheNet) {
  const SurfaceMesh torus = load("genus1/small/torus_16x8.obj"), bob = load("genus1/small/bob_dec300.obj");
  const auto uva = torus_angles(torus, 2, Vec3::Zero()), uvb = torus_angles(bob, 1, Vec3(0.15, 0, 0));
  nlohmann::json doc;
  doc["features"] = nlohmann::json::array();
  for (const auto& [u, v] : {std::pair{0.0, 0.0}, std::pair{M_PI / 2, M_PI}, std::pair{M_PI, 0.0}, std::pair{-M_PI / 2, M_PI}})
    doc["features"].push_back({{"a", torus_vertex_at(uva, u, v)}, {"b", torus_vertex_at(uvb, u, v)}});
  doc["options"] = {{"complete_net", true}};
  cr::SuggestOptions opt;
  opt.count = 16;
  const auto t0 = std::chrono::steady_clock::now();
  const nlohmann::json out = cr::suggest(torus, bob, doc, opt);
  const double ms = ms_since(t0);
  ASSERT_EQ(out["features"].size(), 20u);
  ASSERT_EQ(out["suggestions"].size(), 16u);
  // How far each suggestion is from its true partner by angle (the angles' correspondence).
  double worst = 0.0, sum = 0.0;
  for (const auto& s : out["suggestions"]) {
    const auto& [ua, va] = uva[s["a"]["vertex"].get<size_t>()];
    const auto& [ub, vb] = uvb[s["b"]["vertex"].get<size_t>()];
    const double d = std::hypot(std::remainder(ua - ub, 2 * M_PI), std::remainder(va - vb, 2 * M_PI));
    worst = std::max(worst, d);
    sum += d;
  }
  std::printf("torus -> bob, 4 pairs, 16 suggestions in %.0f ms: angle error mean %.2f, max %.2f rad; alignment %s\n", ms, sum / 16, worst,
              out["alignment"].dump().c_str());
  // Both sides of the handle: features on the inner (cos v < 0) and outer half of the tube, on
  // both meshes.
  for (const auto& [uv, side] : {std::pair{&uva, "a"}, std::pair{&uvb, "b"}}) {
    int inner = 0, outer = 0;
    for (const auto& f : out["features"]) (std::cos((*uv)[f[side].get<size_t>()].second) < 0 ? inner : outer)++;
    EXPECT_GE(inner, 4) << "mesh " << side;
    EXPECT_GE(outer, 4) << "mesh " << side;
  }
  pipeline::MorphRequest req = pipeline::parse_morph_request(out);
  ASSERT_TRUE(req.spec.options.complete_net);
  const pipeline::Morph m = pipeline::run(torus, bob, req);
  expect_merged_invariants(m, 1);
  EXPECT_EQ(static_cast<int>(m.decomposition.patches.size()), 2 * 20);
}

// How often suggest + net completion gives a valid morph on genus-1 pairs, over feature counts
// and pick sets (run with --gtest_also_run_disabled_tests --gtest_filter='*Genus1Census*').
TEST(Suggest, DISABLED_Genus1Census) {
  const SurfaceMesh torus = load("genus1/small/torus_16x8.obj");
  const auto uva = torus_angles(torus, 2, Vec3::Zero());
  for (const char* bname : {"genus1/small/bob_dec300.obj", "genus1/small/bob_dec600.obj", "genus1/medium/bob_tri.obj"}) {
    const SurfaceMesh bob = load(bname);
    const auto uvb = torus_angles(bob, 1, Vec3(0.15, 0, 0));
    for (double phase : {0.0, 0.4, 0.8, 1.2}) {
      for (int count : {8, 12, 16, 20, 26}) {
        nlohmann::json doc;
        doc["features"] = nlohmann::json::array();
        for (int k = 0; k < 4; ++k) {
          const double u = phase + k * M_PI / 2, v = (k % 2) * M_PI + phase;
          doc["features"].push_back({{"a", torus_vertex_at(uva, u, v)}, {"b", torus_vertex_at(uvb, u, v)}});
        }
        doc["options"] = {{"complete_net", true}};
        cr::SuggestOptions opt;
        opt.count = count;
        std::string result = "ok";
        try {
          const nlohmann::json out = cr::suggest(torus, bob, doc, opt);
          const pipeline::Morph m = pipeline::run(torus, bob, pipeline::parse_morph_request(out));
          if (!m.invariants.ok()) result = "merged: " + m.invariants.problem;
        } catch (const Error& e) {
          result = e.what();
        }
        std::printf("%s phase %.1f count %d: %s\n", bname, phase, count, result.substr(0, 150).c_str());
      }
    }
  }
}
