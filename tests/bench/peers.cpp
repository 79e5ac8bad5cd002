// Peers measured in the same run on the same patches (issue 8), binary polymorph_peer_bench:
//   peer/<case>/map_mvc_ours     our map_patch, mean-value weights, every patch (A and B)
//   peer/<case>/map_area_ours    our map_patch, default area-reducing weights
//   peer/<case>/map_mvc_cgal     CGAL Mean_value_coordinates_parameterizer_3, same border,
//                                default solver (Eigen BiCGSTAB + IncompleteLUT)
//   peer/<case>/map_mvc_cgal_sparselu  the same with Eigen SparseLU as its solver
//   peer/<case>/overlay_ours     our overlay_patch of every patch (incl. cell triangulation)
//   peer/<case>/overlay_cgal     CGAL::overlay of the two exact arrangements of every patch
//   peer/<case>/arrangements_cgal  building those two arrangements (insert_non_intersecting_curves)
// All single-threaded, one patch after another. Inputs are prepared untimed: for the mapping
// the decomposition refined by prepare_for_mapping (ours) and one CGAL Surface_mesh per patch
// side (CGAL); for the overlay the default (area) maps, and for CGAL the input segments.
// Counters: V, E, F (arrangement counts summed over patches, see cgal_peer.h),
// mismatched_patches (patches whose V/E/F differ from ours), flips, uv_diff (largest distance
// between CGAL's and our mean-value uv), patches, faces (A + B).

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cgal_peer.h"
#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/io/load.h"
#include "polymorph/overlay/overlay.h"
#include "polymorph/param/map_patches.h"

namespace {

using namespace polymorph;

struct CaseDef {
  std::string name;
  std::string file_a, file_b;  ///< relative to ../shared/data; empty for procedural cases
  int blob_a = 0, blob_b = 0;  ///< blob_data frequencies
  int dense = 0;               ///< > 0: dense_net with this many features, else octahedral
  int iterations = 0;          ///< 0: let Google Benchmark choose
};

struct CaseState {
  const CaseDef* def = nullptr;
  Decomposition d;
  MappingPlan plan;
  size_t faces = 0;
  std::vector<PatchMap> maps;  ///< default options (the pipeline's), the overlay input
  std::vector<PatchMap> mvc;   ///< mean-value maps (CGAL's uv is compared with these)
  std::vector<bench::ArrangementCounts> ours;
  std::vector<int> snap_bits;
  std::vector<bench::CgalOverlay> cgal_overlay;  ///< built on demand
  double cgal_build_ms = 0.0;
  std::vector<std::unique_ptr<bench::CgalMeanValueMap>> cgal_map;  ///< per patch: A, B
};

std::unique_ptr<CaseState> g_current;

CaseState& state_of(const CaseDef& def) {
  if (g_current && g_current->def == &def) return *g_current;
  g_current.reset();
  auto s = std::make_unique<CaseState>();
  s->def = &def;
  SurfaceMesh a, b;
  if (!def.file_a.empty()) {
    a = io::load_mesh_file(test::shared_data(def.file_a)).mesh;
    b = io::load_mesh_file(test::shared_data(def.file_b)).mesh;
  } else {
    a = test::mesh_of(test::blob_data(def.blob_a, 1));
    b = test::mesh_of(test::blob_data(def.blob_b, 2));
  }
  s->faces = a.n_faces() + b.n_faces();
  const FeatureSpec spec = parse_features(def.dense > 0 ? test::dense_net(a, b, def.dense) : test::octahedral_net(a, b));
  s->d = decompose(a, b, spec);
  s->plan = prepare_for_mapping(s->d);
  MappingOptions mvc;
  mvc.method = MappingMethod::kMeanValue;
  for (size_t p = 0; p < s->d.patches.size(); ++p) {
    s->maps.push_back(map_patch(s->d, s->plan, static_cast<int>(p)));
    s->mvc.push_back(map_patch(s->d, s->plan, static_cast<int>(p), mvc));
    const PlanarOverlay o = overlay_patch(s->maps.back());
    s->ours.push_back(bench::overlay_arrangement_counts(o));
    s->snap_bits.push_back(o.stats.snap_bits);
  }
  g_current = std::move(s);
  return *g_current;
}

void common_counters(benchmark::State& st, const CaseState& s) {
  st.counters["faces"] = static_cast<double>(s.faces);
  st.counters["patches"] = static_cast<double>(s.d.patches.size());
}

void count_counters(benchmark::State& st, const std::vector<bench::ArrangementCounts>& c) {
  bench::ArrangementCounts sum;
  for (const auto& x : c) {
    sum.vertices += x.vertices;
    sum.edges += x.edges;
    sum.faces += x.faces;
  }
  st.counters["V"] = static_cast<double>(sum.vertices);
  st.counters["E"] = static_cast<double>(sum.edges);
  st.counters["F"] = static_cast<double>(sum.faces);
}

void map_ours(benchmark::State& st, const CaseDef& def, MappingMethod method) {
  CaseState& s = state_of(def);
  MappingOptions opt;
  opt.method = method;
  int flips = 0;
  for (auto _ : st) {
    flips = 0;
    for (size_t p = 0; p < s.d.patches.size(); ++p) {
      const PatchMap m = map_patch(s.d, s.plan, static_cast<int>(p), opt);
      flips += m.stats_a.flips + m.stats_b.flips;
      benchmark::DoNotOptimize(m.a.uv.data());
    }
  }
  common_counters(st, s);
  st.counters["flips"] = flips;
}

void map_cgal(benchmark::State& st, const CaseDef& def, bench::CgalMeanValueMap::Solver solver) {
  CaseState& s = state_of(def);
  if (s.cgal_map.empty())
    for (const PatchMap& m : s.mvc) {
      s.cgal_map.push_back(std::make_unique<bench::CgalMeanValueMap>(s.d.mesh_a, m.a));
      s.cgal_map.push_back(std::make_unique<bench::CgalMeanValueMap>(s.d.mesh_b, m.b));
    }
  for (auto _ : st)
    for (auto& m : s.cgal_map) m->parameterize(solver);
  int flips = 0;
  double diff = 0.0;
  for (size_t p = 0; p < s.mvc.size(); ++p)
    for (int k = 0; k < 2; ++k) {
      const MappedPatchSide& ours = k == 0 ? s.mvc[p].a : s.mvc[p].b;
      const std::vector<Vec2> uv = s.cgal_map[2 * p + static_cast<size_t>(k)]->uv();
      flips += bench::count_flips(uv, ours.triangles);
      for (size_t v = 0; v < uv.size(); ++v) diff = std::max(diff, (uv[v] - ours.uv[v]).norm());
    }
  common_counters(st, s);
  st.counters["flips"] = flips;
  st.counters["uv_diff"] = diff;
}

void overlay_ours(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  for (auto _ : st)
    for (const PatchMap& m : s.maps) benchmark::DoNotOptimize(overlay_patch(m).triangles.data());
  common_counters(st, s);
  count_counters(st, s.ours);
}

void ensure_cgal_overlay(CaseState& s) {
  if (!s.cgal_overlay.empty()) return;
  for (size_t p = 0; p < s.maps.size(); ++p) s.cgal_overlay.emplace_back(s.maps[p], s.snap_bits[p]);
  const auto t0 = std::chrono::steady_clock::now();
  for (auto& c : s.cgal_overlay) c.build();
  s.cgal_build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

void arrangements_cgal(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  ensure_cgal_overlay(s);
  for (auto _ : st)
    for (auto& c : s.cgal_overlay) c.build();
  size_t segments = 0;
  for (const auto& c : s.cgal_overlay) segments += c.segments_a() + c.segments_b();
  common_counters(st, s);
  st.counters["segments"] = static_cast<double>(segments);
}

void overlay_cgal(benchmark::State& st, const CaseDef& def) {
  CaseState& s = state_of(def);
  ensure_cgal_overlay(s);
  for (auto _ : st)
    for (auto& c : s.cgal_overlay) benchmark::DoNotOptimize(c.overlay());
  std::vector<bench::ArrangementCounts> counts;
  int mismatched = 0;
  for (size_t p = 0; p < s.cgal_overlay.size(); ++p) {
    counts.push_back(s.cgal_overlay[p].counts());
    if (!(counts.back() == s.ours[p])) ++mismatched;
  }
  common_counters(st, s);
  count_counters(st, counts);
  st.counters["mismatched_patches"] = mismatched;
}

const std::vector<CaseDef>& cases() {
  static const std::vector<CaseDef> c = {
      {"real_small", "genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj"},
      {"paper_86", "", "", 25, 46, 45},
      {"real_medium", "genus0/medium/spot_triangulated.obj", "genus0/medium/blub_triangulated.obj"},
      {"blob_10k", "", "", 35, 32},
      {"blob_40k", "", "", 71, 64, 0, 3},
      {"blob_160k", "", "", 141, 128, 0, 1},
  };
  return c;
}

bool register_all() {
  for (const CaseDef& c : cases()) {
    const auto reg = [&c](const std::string& what, std::function<void(benchmark::State&)> fn) {
      auto* b = benchmark::RegisterBenchmark(("peer/" + c.name + "/" + what).c_str(), std::move(fn));
      b->Unit(benchmark::kMillisecond)->UseRealTime();
      if (c.iterations > 0) b->Iterations(c.iterations);
    };
    reg("map_mvc_ours", [&c](benchmark::State& st) { map_ours(st, c, MappingMethod::kMeanValue); });
    reg("map_area_ours", [&c](benchmark::State& st) { map_ours(st, c, MappingMethod::kArea); });
    reg("map_mvc_cgal", [&c](benchmark::State& st) { map_cgal(st, c, bench::CgalMeanValueMap::Solver::kDefault); });
    reg("map_mvc_cgal_sparselu", [&c](benchmark::State& st) { map_cgal(st, c, bench::CgalMeanValueMap::Solver::kSparseLu); });
    reg("overlay_ours", [&c](benchmark::State& st) { overlay_ours(st, c); });
    reg("arrangements_cgal", [&c](benchmark::State& st) { arrangements_cgal(st, c); });
    reg("overlay_cgal", [&c](benchmark::State& st) { overlay_cgal(st, c); });
  }
  return true;
}

[[maybe_unused]] const bool g_registered = register_all();

}  // namespace
