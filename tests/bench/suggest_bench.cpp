// Suggested pairs (correspond/suggest.h) at 2 x 200k faces: two procedural blobs of 199,712 faces
// each, 20 suggestions from 6 picked pairs (Umeyama + warp) and from none (principal axes + ICP
// over every start, then the warp for the close ones). Engine threads: 2, as the CLI's default.

#include <benchmark/benchmark.h>

#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/correspond/suggest.h"

namespace {

using namespace polymorph;

const SurfaceMesh& blob_a() {
  static const SurfaceMesh m = test::mesh_of(test::blob_data(158, 1));
  return m;
}
const SurfaceMesh& blob_b() {
  static const SurfaceMesh m = test::mesh_of(test::blob_data(158, 2));
  return m;
}

void run_suggest(benchmark::State& state, int picked) {
  const SurfaceMesh &a = blob_a(), &b = blob_b();
  FeatureSpec spec;
  const auto dirs = test::spread_directions(6);
  for (int k = 0; k < picked; ++k) {
    FeaturePair p;
    p.a.point = dirs[static_cast<size_t>(k)];
    p.b.point = dirs[static_cast<size_t>(k)] * 1.1;
    spec.features.push_back(p);
  }
  correspond::SuggestOptions opt;
  opt.count = 20;
  double confidence = 0.0;
  for (auto _ : state) {
    const correspond::SuggestResult r = correspond::suggest_pairs(a, b, spec, opt);
    confidence = 0.0;
    for (const auto& s : r.suggestions) confidence += s.confidence / static_cast<double>(r.suggestions.size());
  }
  state.counters["faces"] = static_cast<double>(a.n_faces() + b.n_faces());
  state.counters["mean_confidence"] = confidence;
}

void BM_Suggest200kFromPairs(benchmark::State& s) { run_suggest(s, 6); }
void BM_Suggest200kPrincipalAxes(benchmark::State& s) { run_suggest(s, 0); }

}  // namespace

BENCHMARK(BM_Suggest200kFromPairs)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Suggest200kPrincipalAxes)->Unit(benchmark::kMillisecond)->Iterations(3);
