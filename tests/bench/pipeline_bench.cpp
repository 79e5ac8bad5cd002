// Per-stage and end-to-end timings of the morph pipeline (issue 8), on real pairs from
// ../shared/data at three sizes, procedural blob pairs from ~10k to ~400k triangles per mesh
// (octahedral nets), the paper-sized dense case (45 features, 86 patches) and chain previews.
//
// Benchmarks are named "pipeline/<case>/<stage>" with counters faces_a, faces_b, faces (A + B)
// so tests/bench/report.py can plot time against size per stage. Stages are timed alone: the
// inputs of a stage are computed once, untimed, and cached for the current case only (a timed
// stage's first result is kept as the next stage's input, so large cases are not recomputed).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/export/draco.h"
#include "polymorph/export/gltf.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/io/load.h"
#include "polymorph/morph/arap.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/overlay/overlay.h"
#include "polymorph/param/map_patches.h"
#include "polymorph/pipeline/pipeline.h"

namespace {

using namespace polymorph;

struct CaseDef {
  std::string name;
  std::string file_a, file_b;   ///< relative to ../shared/data; empty for procedural cases
  int blob_a = 0, blob_b = 0;   ///< blob_data frequencies for procedural cases
  int dense = 0;                ///< > 0: dense_net with this many features, else octahedral
};

/// Everything computed for one case, stage by stage (each built once, untimed, when needed).
struct CaseState {
  const CaseDef* def = nullptr;
  SurfaceMesh a, b;
  FeatureSpec spec;
  std::unique_ptr<Decomposition> decomposed;  ///< after decompose
  std::unique_ptr<Decomposition> mapped;      ///< after map_patches (refined)
  std::vector<PatchMap> maps;
  std::unique_ptr<MergedMesh> merged;
  std::unique_ptr<morph::Trajectories> traj;
  std::unique_ptr<pipeline::MorphResult> aligned;  ///< the whole pipeline's result (what arap runs on)
};

std::unique_ptr<CaseState> g_current;  // one case at a time, so large cases do not pile up

SurfaceMesh load_shared(const std::string& rel) { return io::load_mesh_file(test::shared_data(rel)).mesh; }

CaseState& state_of(const CaseDef& def) {
  if (g_current && g_current->def == &def) return *g_current;
  g_current.reset();
  auto s = std::make_unique<CaseState>();
  s->def = &def;
  if (!def.file_a.empty()) {
    s->a = load_shared(def.file_a);
    s->b = load_shared(def.file_b);
  } else {
    s->a = test::mesh_of(test::blob_data(def.blob_a, 1));
    s->b = test::mesh_of(test::blob_data(def.blob_b, 2));
  }
  s->spec = parse_features(def.dense > 0 ? test::dense_net(s->a, s->b, def.dense) : test::octahedral_net(s->a, s->b));
  g_current = std::move(s);
  return *g_current;
}

const Decomposition& decomposed(CaseState& s) {
  if (!s.decomposed) s.decomposed = std::make_unique<Decomposition>(decompose(s.a, s.b, s.spec));
  return *s.decomposed;
}
void ensure_mapped(CaseState& s) {
  if (s.mapped) return;
  s.mapped = std::make_unique<Decomposition>(decomposed(s));
  s.maps = map_patches(*s.mapped);
}
const MergedMesh& merged(CaseState& s) {
  ensure_mapped(s);
  if (!s.merged) s.merged = std::make_unique<MergedMesh>(merge_patches(*s.mapped, s.maps));
  return *s.merged;
}
const morph::Trajectories& trajectories(CaseState& s) {
  if (!s.traj) s.traj = std::make_unique<morph::Trajectories>(morph::compute_trajectories(merged(s), morph::TrajectorySettings{}));
  return *s.traj;
}

void size_counters(benchmark::State& st, const CaseState& s) {
  st.counters["faces_a"] = static_cast<double>(s.a.n_faces());
  st.counters["faces_b"] = static_cast<double>(s.b.n_faces());
  st.counters["faces"] = static_cast<double>(s.a.n_faces() + s.b.n_faces());
}

/// The stage bodies. Each returns nothing; results go through DoNotOptimize.
void stage_load(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  for (auto _ : st) {
    const io::LoadedMesh la = io::load_mesh_file(test::shared_data(def.file_a));
    const io::LoadedMesh lb = io::load_mesh_file(test::shared_data(def.file_b));
    benchmark::DoNotOptimize(la.mesh.n_faces() + lb.mesh.n_faces());
  }
  size_counters(st, s);
}

void stage_decompose(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  size_t patches = 0;
  for (auto _ : st) {
    Decomposition d = decompose(s.a, s.b, s.spec);
    patches = d.patches.size();
    benchmark::DoNotOptimize(d.patches.data());
  }
  size_counters(st, s);
  st.counters["patches"] = static_cast<double>(patches);
}

void stage_map(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  const Decomposition& d0 = decomposed(s);
  for (auto _ : st) {
    st.PauseTiming();
    auto d = std::make_unique<Decomposition>(d0);
    st.ResumeTiming();
    std::vector<PatchMap> maps = map_patches(*d);
    benchmark::DoNotOptimize(maps.data());
    st.PauseTiming();
    if (!s.mapped) {  // the later stages start from this result instead of mapping again
      s.mapped = std::move(d);
      s.maps = std::move(maps);
    }
    st.ResumeTiming();
  }
  size_counters(st, s);
  st.counters["patches"] = static_cast<double>(d0.patches.size());
}

void stage_overlay(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  ensure_mapped(s);
  size_t faces = 0;
  for (auto _ : st) {
    MergedMesh m = merge_patches(*s.mapped, s.maps);
    faces = m.n_faces();
    benchmark::DoNotOptimize(m.faces.data());
    st.PauseTiming();
    if (!s.merged) s.merged = std::make_unique<MergedMesh>(std::move(m));
    st.ResumeTiming();
  }
  size_counters(st, s);
  st.counters["merged_faces"] = static_cast<double>(faces);
}

void stage_trajectories(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  const MergedMesh& m = merged(s);
  for (auto _ : st) {
    morph::Trajectories t = morph::compute_trajectories(m, morph::TrajectorySettings{});
    benchmark::DoNotOptimize(t.p1.data());
    st.PauseTiming();
    if (!s.traj) s.traj = std::make_unique<morph::Trajectories>(std::move(t));
    st.ResumeTiming();
  }
  size_counters(st, s);
  st.counters["merged_vertices"] = static_cast<double>(m.n_vertices());
}

// as-rigid-as-possible interpolation (morph/arap.h) on the merged mesh of the whole pipeline (as
// e2e, with alignment): the set-up and factorization, then the 15 inner keys of a 17-key morph
// (counter ms_per_key: the wall time of all keys on the pipeline's 2 threads over 15).
std::vector<int> feature_vertices(const MergedMesh& m) {
  std::vector<int> held;
  for (size_t v = 0; v < m.n_vertices(); ++v)
    if (m.feature[v] >= 0) held.push_back(static_cast<int>(v));
  return held;
}

// The merged mesh a morph gets (the pipeline with its alignment, as e2e), built once per case.
const MergedMesh& aligned_merged(CaseState& s) {
  if (!s.aligned) s.aligned = std::make_unique<pipeline::MorphResult>(pipeline::run(s.a, s.b, s.spec));
  return s.aligned->merged;
}

void stage_arap_factor(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  const MergedMesh& m = aligned_merged(s);
  const std::vector<int> held = feature_vertices(m);
  for (auto _ : st) {
    morph::ArapInterpolator arap(m, held, morph::RigidPose{}, 2);
    benchmark::DoNotOptimize(&arap);
  }
  size_counters(st, s);
  st.counters["merged_vertices"] = static_cast<double>(m.n_vertices());
}

void stage_arap_keys(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  const MergedMesh& m = aligned_merged(s);
  const morph::Trajectories t = morph::compute_trajectories(m, morph::TrajectorySettings{});
  const morph::ArapInterpolator arap(m, feature_vertices(m), morph::RigidPose{}, 2);
  double ms = 0.0;
  int runs = 0;
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    const morph::Keyframes k = arap.solve(m, t, 17);
    ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ++runs;
    benchmark::DoNotOptimize(k.keys.data());
  }
  size_counters(st, s);
  st.counters["merged_vertices"] = static_cast<double>(m.n_vertices());
  st.counters["ms_per_key"] = runs ? ms / runs / 15.0 : 0.0;
}

void stage_glb(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  const MergedMesh& m = merged(s);
  const morph::Trajectories& t = trajectories(s);
  size_t bytes = 0;
  for (auto _ : st) {
    const std::string glb = exporter::write_morph_glb(m, t);
    bytes = glb.size();
    benchmark::DoNotOptimize(glb.data());
  }
  size_counters(st, s);
  st.counters["bytes"] = static_cast<double>(bytes);
}

void stage_draco(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  const MergedMesh& m = merged(s);
  const morph::Trajectories& t = trajectories(s);
  size_t bytes = 0;
  for (auto _ : st) {
    const auto patches = exporter::encode_draco_patches(m, t);
    bytes = 0;
    for (const auto& p : patches) bytes += p.bytes.size();
    benchmark::DoNotOptimize(patches.data());
  }
  size_counters(st, s);
  st.counters["bytes"] = static_cast<double>(bytes);
}

/// End to end from meshes in memory: pipeline::run (decompose, map and overlay on 2 threads,
/// invariant checks), trajectories and the .glb.
void stage_e2e(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  size_t faces = 0, patches = 0;
  for (auto _ : st) {
    pipeline::MorphResult r = pipeline::run(s.a, s.b, s.spec);
    if (!r.invariants.ok()) st.SkipWithError(("merged invariants: " + r.invariants.problem).c_str());
    const auto t = morph::compute_trajectories(r.merged, morph::TrajectorySettings{});
    const std::string glb = exporter::write_morph_glb(r.merged, t);
    benchmark::DoNotOptimize(glb.data());
    faces = r.merged.n_faces();
    patches = r.decomposition.patches.size();
  }
  size_counters(st, s);
  st.counters["merged_faces"] = static_cast<double>(faces);
  st.counters["patches"] = static_cast<double>(patches);
}

/// Chain preview: PathFinder queries along the 12 octahedron chains of a ~200k-vertex blob;
/// the counter median_ms is the median query latency.
void chain_preview(benchmark::State& st, int n) {
  g_current.reset();
  const SurfaceMesh m = test::mesh_of(test::blob_data(n, 3));
  const FeatureSpec spec = parse_features(test::octahedral_net(m, m));
  const std::vector<Vertex> f = resolve_features(spec, m, 'a');
  const PathFinder finder(m);
  std::vector<double> ms;
  size_t i = 0;
  for (auto _ : st) {
    const ChainSpec& c = spec.chains[i++ % spec.chains.size()];
    const auto t0 = std::chrono::steady_clock::now();
    const PathResult r = finder.shortest_path(f[static_cast<size_t>(c.from)].idx(), f[static_cast<size_t>(c.to)].idx());
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (!r.found()) st.SkipWithError("no path");
    benchmark::DoNotOptimize(r.length);
  }
  std::sort(ms.begin(), ms.end());
  st.counters["vertices"] = static_cast<double>(m.n_vertices());
  st.counters["median_ms"] = ms.empty() ? 0.0 : ms[ms.size() / 2];
}

const std::vector<CaseDef>& cases() {
  static const std::vector<CaseDef> c = {
      {"real_small", "genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj"},
      {"real_medium", "genus0/medium/spot_triangulated.obj", "genus0/medium/blub_triangulated.obj"},
      {"real_large", "genus0/large/spot_loop2.obj", "genus0/large/fish_loop1.obj"},
      // blob_data(n) has 8 n^2 triangles; B is subdivided differently and jittered with another seed.
      {"blob_10k", "", "", 35, 32},     // 9800 / 8192
      {"blob_40k", "", "", 71, 64},     // 40328 / 32768
      {"blob_160k", "", "", 141, 128},  // 159048 / 131072
      {"blob_400k", "", "", 224, 200},  // 401408 / 320000
      {"paper_86", "", "", 25, 46, 45}, // 5000 / 16928 triangles, 45 features, 86 patches
  };
  return c;
}

bool register_all() {
  using Fn = void (*)(benchmark::State&, const CaseDef&);
  const std::vector<std::pair<std::string, Fn>> stages = {
      {"load", stage_load},           {"decompose", stage_decompose}, {"map", stage_map},
      {"overlay", stage_overlay},     {"trajectories", stage_trajectories}, {"glb", stage_glb},
      {"draco", stage_draco},         {"arap_factor", stage_arap_factor}, {"arap_keys", stage_arap_keys},
      {"e2e", stage_e2e}};
  for (const CaseDef& c : cases()) {
    const bool big = c.blob_a >= 141 || c.name == "real_large";
    for (const auto& [stage, fn] : stages) {
      if (stage == "load" && c.file_a.empty()) continue;
      auto* b = benchmark::RegisterBenchmark(("pipeline/" + c.name + "/" + stage).c_str(),
                                             [f = fn, &c](benchmark::State& st) { f(st, c); });
      b->Unit(benchmark::kMillisecond)->UseRealTime();
      if (big) b->Iterations(1);  // keeps the whole suite to minutes on 2 shared cores
    }
  }
  benchmark::RegisterBenchmark("pipeline/chain_preview_200k", [](benchmark::State& st) { chain_preview(st, 224); })
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->Iterations(60);
  return true;
}

[[maybe_unused]] const bool g_registered = register_all();

}  // namespace
