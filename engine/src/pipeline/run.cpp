// The whole morph from two meshes and a feature spec.

#include <chrono>

#include "polymorph/decompose/decompose.h"
#include "polymorph/pipeline/pipeline.h"
#include "polymorph/pipeline/stage_clock.h"

namespace polymorph::pipeline {

MorphResult run(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec, const PipelineOptions& options,
                const RunOptions& run) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const double c0 = process_cpu_ms();
  if (run.cancel && run.cancel->load()) throw Error(ErrorCode::kCanceled, "the run was canceled");
  if (run.on_progress) run.on_progress("decompose", 0.0);
  NetOptions net = spec.options;
  if (run.cancel) net.cancel = run.cancel;
  net.threads = options.threads;
  Decomposition d = decompose(a, b, spec, net);
  const double decompose_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (run.on_progress) run.on_progress("decompose", 1.0);
  const double decompose_cpu_ms = process_cpu_ms() - c0;
  MorphResult res = run_decomposed(std::move(d), options, run);
  res.stats["timings_ms"]["decompose"] = decompose_ms;
  res.stats["cpu_ms"]["decompose"] = decompose_cpu_ms;
  res.stats["cpu_ms"]["total"] = process_cpu_ms() - c0;
  res.stats["timings_ms"]["total"] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  res.stats["inputs"] = {{"a", {{"vertices", a.n_vertices()}, {"faces", a.n_faces()}}},
                         {"b", {{"vertices", b.n_vertices()}, {"faces", b.n_faces()}}},
                         {"features", spec.features.size()},
                         {"chains", res.decomposition.chains.size()}};
  if (!res.decomposition.warnings.empty()) res.stats["warnings"] = res.decomposition.warnings;
  return res;
}

}  // namespace polymorph::pipeline
