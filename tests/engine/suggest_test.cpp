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
