// The stages after the decomposition: mapping and overlay per patch (on worker threads),
// joining, invariant checks and the stats JSON.

#include "polymorph/pipeline/pipeline.h"

#include <algorithm>
#include <chrono>

#include "polymorph/core/parallel.h"
#include "polymorph/pipeline/stage_clock.h"

namespace polymorph::pipeline {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void check_cancel(const RunOptions& run) {
  if (run.cancel && run.cancel->load()) throw Error(ErrorCode::kCanceled, "the run was canceled");
}

void progress(const RunOptions& run, const std::string& stage, double fraction) {
  if (run.on_progress) run.on_progress(stage, fraction);
}

nlohmann::json invariants_json(const MergedInvariants& inv) {
  return {{"ok", inv.ok()},
          {"problem", inv.problem},
          {"manifold", inv.manifold},
          {"closed", inv.closed},
          {"components", inv.components},
          {"genus", inv.genus},
          {"expected_genus", inv.expected_genus},
          {"area_a", inv.area_a},
          {"area_b", inv.area_b},
          {"area_error_a", inv.area_error_a},
          {"area_error_b", inv.area_error_b},
          {"missing_vertices_a", inv.missing_vertices_a},
          {"missing_vertices_b", inv.missing_vertices_b},
          {"flips_2d", inv.flips_2d},
          {"size_ratio", inv.size_ratio}};
}

}  // namespace

MorphResult run_decomposed(Decomposition d, const PipelineOptions& options, const RunOptions& run) {
  MorphResult res;
  const auto t_start = Clock::now();
  nlohmann::json timings = nlohmann::json::object();
  nlohmann::json cpu = nlohmann::json::object();
  const double cpu_start = process_cpu_ms();
  double c0 = cpu_start;
  check_cancel(run);
  const std::function<void()> cancel_check = [&run] { check_cancel(run); };

  // Mapping.
  auto t0 = Clock::now();
  progress(run, "map", 0.0);
  MappingPlan plan = prepare_for_mapping(d);
  const ChainAlignStats chain_align = align_chain_parameters(plan, options.align);
  const int n = static_cast<int>(d.patches.size());
  if (run.on_patch_count) run.on_patch_count(n);
  std::vector<PatchMap> maps(static_cast<size_t>(n));
  parallel::ordered(
      n, options.threads, cancel_check, [&](int p) { maps[static_cast<size_t>(p)] = map_patch(d, plan, p, options.mapping); },
      [&](int p) { progress(run, "map", static_cast<double>(p + 1) / n); });
  timings["map"] = ms_since(t0);
  cpu["map"] = process_cpu_ms() - c0;
  check_cancel(run);

  // Alignment of the two maps of each patch (the mapping stats become those of the aligned maps).
  t0 = Clock::now();
  c0 = process_cpu_ms();
  std::vector<AlignStats> align_stats(static_cast<size_t>(n));
  AlignOptions align = options.align;
  align.snap_bits = options.overlay.snap_bits;  // aligned points on the overlay's own grid
  if (align.method != AlignMethod::kNone) {
    progress(run, "align", 0.0);
    parallel::ordered(
        n, options.threads, cancel_check,
        [&](int p) { align_stats[static_cast<size_t>(p)] = align_patch(d, maps[static_cast<size_t>(p)], align); },
        [&](int p) { progress(run, "align", static_cast<double>(p + 1) / n); });
  }
  timings["align"] = ms_since(t0);
  cpu["align"] = process_cpu_ms() - c0;
  check_cancel(run);

  // Overlay, joined in patch order.
  t0 = Clock::now();
  c0 = process_cpu_ms();
  progress(run, "overlay", 0.0);
  // Workers overlay a patch and convert it into its part of the merged mesh; the calling
  // thread only joins the parts (in patch order) and drops each once joined.
  std::vector<PlanarOverlayStats> overlay_stats(static_cast<size_t>(n));
  std::vector<MergedPatchPart> parts(static_cast<size_t>(n));
  MergedMeshBuilder builder(d);
  parallel::ordered(
      n, options.threads, cancel_check,
      [&](int p) {
        const PlanarOverlay ov = overlay_patch(maps[static_cast<size_t>(p)], options.overlay);
        overlay_stats[static_cast<size_t>(p)] = ov.stats;
        parts[static_cast<size_t>(p)] = builder.prepare(maps[static_cast<size_t>(p)], ov);
      },
      [&](int p) {
        builder.add(parts[static_cast<size_t>(p)]);
        parts[static_cast<size_t>(p)] = MergedPatchPart();
        if (run.on_patch_done) run.on_patch_done(p, builder.mesh());
        progress(run, "overlay", static_cast<double>(p + 1) / n);
      });
  res.merged = builder.take();
  timings["overlay"] = ms_since(t0);
  cpu["overlay"] = process_cpu_ms() - c0;
  check_cancel(run);

  // Invariants.
  if (options.check) {
    t0 = Clock::now();
    c0 = process_cpu_ms();
    progress(run, "check", 0.0);
    res.invariants = check_merged(d, res.merged);
    timings["check"] = ms_since(t0);
    cpu["check"] = process_cpu_ms() - c0;
    progress(run, "check", 1.0);
  }

  // Stats.
  nlohmann::json& st = res.stats;
  int flips = 0;
  long crossings = 0;
  double ad_sum = 0, ang_sum = 0, weight = 0;
  nlohmann::json per_patch = nlohmann::json::array();
  std::vector<size_t> merged_faces(static_cast<size_t>(n), 0);
  for (int p : res.merged.face_patch)
    if (p >= 0 && p < n) ++merged_faces[static_cast<size_t>(p)];
  for (int p = 0; p < n; ++p) {
    const PatchMap& m = maps[static_cast<size_t>(p)];
    const PlanarOverlayStats& ov = overlay_stats[static_cast<size_t>(p)];
    flips += m.stats_a.flips + m.stats_b.flips;
    crossings += ov.crossings;
    const double wa = static_cast<double>(m.a.triangles.size()), wb = static_cast<double>(m.b.triangles.size());
    ad_sum += m.stats_a.area_distortion * wa + m.stats_b.area_distortion * wb;
    ang_sum += m.stats_a.angle_distortion * wa + m.stats_b.angle_distortion * wb;
    weight += wa + wb;
    per_patch.push_back({{"patch", p},
                         {"sides", m.corners.size()},
                         {"faces_a", m.a.triangles.size()},
                         {"faces_b", m.b.triangles.size()},
                         {"merged_faces", merged_faces[static_cast<size_t>(p)]},
                         {"crossings", ov.crossings},
                         {"flips_a", m.stats_a.flips},
                         {"flips_b", m.stats_b.flips},
                         {"area_distortion_a", m.stats_a.area_distortion},
                         {"area_distortion_b", m.stats_b.area_distortion},
                         {"angle_distortion_a", m.stats_a.angle_distortion},
                         {"angle_distortion_b", m.stats_b.angle_distortion}});
  }
  st["patches"] = n;
  st["mapping"] = std::string(mapping_method_name(options.mapping.method));
  st["align"] = align_stats_json(align_stats, align, chain_align);
  int finest_snap = 64;
  for (const PlanarOverlayStats& ov : overlay_stats) finest_snap = std::min(finest_snap, ov.snap_bits);
  st["overlay_snap_bits"] = n > 0 ? finest_snap : options.overlay.snap_bits;
  st["merged"] = {{"vertices", res.merged.n_vertices()},
                  {"faces", res.merged.n_faces()},
                  {"crossings", crossings}};
  st["refined"] = {{"a", {{"vertices", d.mesh_a.n_vertices()}, {"faces", d.mesh_a.n_faces()}}},
                   {"b", {{"vertices", d.mesh_b.n_vertices()}, {"faces", d.mesh_b.n_faces()}}}};
  // Against the meshes as given (the bar: merged faces <= 3 x (A + B faces)); also against the
  // refined meshes the overlay received (routing and mapping split some edges).
  const double refined_faces = static_cast<double>(d.mesh_a.n_faces() + d.mesh_b.n_faces());
  const double input_faces = static_cast<double>(input_face_count(d));
  st["size_ratio"] = input_faces > 0 ? static_cast<double>(res.merged.n_faces()) / input_faces : 0.0;
  st["size_ratio_refined"] = refined_faces > 0 ? static_cast<double>(res.merged.n_faces()) / refined_faces : 0.0;
  st["mapping_splits"] = {{"chain_edges", plan.split_chain_edges},
                          {"interior_edges", plan.split_interior_edges},
                          {"faces", plan.split_faces}};
  st["flips"] = flips;
  st["area_distortion"] = weight > 0 ? ad_sum / weight : 0.0;
  st["angle_distortion"] = weight > 0 ? ang_sum / weight : 0.0;
  if (options.check) {
    st["area_error_a"] = res.invariants.area_error_a;
    st["area_error_b"] = res.invariants.area_error_b;
    st["merged"]["flips_2d"] = res.invariants.flips_2d;
    st["invariants"] = invariants_json(res.invariants);
  }
  st["per_patch"] = std::move(per_patch);
  timings["total"] = ms_since(t_start);
  cpu["total"] = process_cpu_ms() - cpu_start;
  st["timings_ms"] = std::move(timings);
  st["cpu_ms"] = std::move(cpu);
  res.decomposition = std::move(d);
  res.maps = std::move(maps);
  return res;
}

}  // namespace polymorph::pipeline
