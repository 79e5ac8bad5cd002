// Feature nets: one chain query (PathFinder) and a whole decomposition on the largest genus-0
// shared pair (spot_loop2 <-> fish_loop1, octahedral net), and chain queries on a 200k-vertex
// procedural blob.

#include <benchmark/benchmark.h>

#include <random>

#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/io/load.h"

namespace {

using namespace polymorph;

const SurfaceMesh& large_a() {
  static const SurfaceMesh m = io::load_mesh_file(std::string(POLYMORPH_SHARED_DATA) + "/genus0/large/spot_loop2.obj").mesh;
  return m;
}
const SurfaceMesh& large_b() {
  static const SurfaceMesh m = io::load_mesh_file(std::string(POLYMORPH_SHARED_DATA) + "/genus0/large/fish_loop1.obj").mesh;
  return m;
}
const SurfaceMesh& blob200k() {
  static const SurfaceMesh m = test::mesh_of(test::blob_data(224, 3));  // 200706 vertices
  return m;
}

/// Pairs of vertices: `steps` random edge steps apart (a chain preview between nearby
/// features), or fully random (steps < 0: across the mesh).
std::vector<std::pair<int, int>> query_pairs(const SurfaceMesh& m, int steps) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(m.n_vertices()) - 1);
  std::vector<std::pair<int, int>> out;
  for (int k = 0; k < 64; ++k) {
    const int s = pick(rng);
    if (steps < 0) {
      out.emplace_back(s, pick(rng));
      continue;
    }
    Vertex v(s);
    for (int i = 0; i < steps; ++i) {
      const auto nb = m.neighbors(v);
      v = nb[rng() % nb.size()];
    }
    out.emplace_back(s, v.idx());
  }
  return out;
}

void run_queries(benchmark::State& state, const SurfaceMesh& m, int steps) {
  const PathFinder pf(m);
  const auto pairs = query_pairs(m, steps);
  size_t i = 0;
  for (auto _ : state) {
    const auto& [s, t] = pairs[i++ % pairs.size()];
    benchmark::DoNotOptimize(pf.shortest_path(s, t));
  }
  state.counters["vertices"] = static_cast<double>(m.n_vertices());
}

void BM_ChainQueryLargeNear(benchmark::State& s) { run_queries(s, large_a(), 30); }
void BM_ChainQueryLargeRandom(benchmark::State& s) { run_queries(s, large_a(), -1); }
void BM_ChainQuery200kNear(benchmark::State& s) { run_queries(s, blob200k(), 30); }
void BM_ChainQuery200kRandom(benchmark::State& s) { run_queries(s, blob200k(), -1); }

void BM_PathFinderBuild200k(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(PathFinder(blob200k()));
}

void BM_DecomposeLargestGenus0(benchmark::State& state) {
  const FeatureSpec spec = parse_features(test::octahedral_net(large_a(), large_b()));
  size_t patches = 0;
  for (auto _ : state) {
    const Decomposition d = decompose(large_a(), large_b(), spec);
    patches = d.patches.size();
  }
  state.counters["patches"] = static_cast<double>(patches);
  state.counters["triangles"] = static_cast<double>(large_a().n_faces() + large_b().n_faces());
}

void BM_DecomposeDenseBlob(benchmark::State& state) {
  static const SurfaceMesh a = test::mesh_of(test::blob_data(25, 1)), b = test::mesh_of(test::blob_data(46, 2));
  const FeatureSpec spec = parse_features(test::dense_net(a, b, 45));
  for (auto _ : state) benchmark::DoNotOptimize(decompose(a, b, spec));
}

}  // namespace

BENCHMARK(BM_ChainQueryLargeNear)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ChainQueryLargeRandom)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ChainQuery200kNear)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ChainQuery200kRandom)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PathFinderBuild200k)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecomposeLargestGenus0)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_DecomposeDenseBlob)->Unit(benchmark::kMillisecond);
