// polymorph morph A B --features F.json -o OUT.glb: the whole morph (decompose, map, overlay,
// checks) written as a glTF with a straight-line morph target, stats JSON on stdout.

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>

#include "command.h"
#include "polymorph/export/gltf.h"
#include "polymorph/io/gltf.h"
#include "polymorph/io/load.h"
#include "polymorph/pipeline/pipeline.h"

namespace polymorph::cli {
namespace {

// Input files that cannot be read are bad input (exit 2), not an internal error.
io::LoadedMesh load_input(const std::string& path, const char* which) {
  try {
    return io::load_mesh_file(path);
  } catch (const Error& e) {
    if (e.code() == ErrorCode::kIoError) throw Error(ErrorCode::kInvalidArgument, std::string("mesh ") + which + ": " + e.what());
    throw Error(e.code(), std::string("mesh ") + which + " (" + path + "): " + e.what(), e.details());
  }
}

FeatureSpec load_features(const std::string& path) {
  std::string text;
  try {
    text = io::read_file(path);
  } catch (const Error& e) {
    throw Error(ErrorCode::kInvalidFeatures, std::string("feature file: ") + e.what());
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorCode::kInvalidFeatures, path + ": not valid JSON: " + e.what());
  }
  return parse_features(j);
}

int run_morph(const std::vector<std::string>& argv) {
  Args args(argv, {"--features", "-o", "--out", "--stats", "--mapping", "--routing", "--threads"}, {"--quiet"});
  if (args.positional().size() != 2) throw UsageError{"expected two mesh files A and B"};
  if (!args.has("--features")) throw UsageError{"--features F.json is required"};
  const std::string out = args.has("-o") ? args.get("-o") : args.get("--out");
  if (out.empty()) throw UsageError{"-o OUT.glb is required"};

  pipeline::PipelineOptions opt;
  opt.mapping.method = parse_mapping_method(args.get("--mapping", "area"));
  if (args.has("--threads")) {
    const std::string t = args.get("--threads");
    char* end = nullptr;
    const long n = std::strtol(t.c_str(), &end, 10);
    if (end == t.c_str() || *end != '\0' || n < 1 || n > 64) throw UsageError{"--threads expects 1..64, got '" + t + "'"};
    opt.threads = static_cast<int>(n);
  }
  FeatureSpec spec = load_features(args.get("--features"));
  if (args.has("--routing")) {
    const std::string r = args.get("--routing");
    if (r == "consistent") spec.options.routing = Routing::kConsistent;
    else if (r == "sequential") spec.options.routing = Routing::kSequential;
    else throw UsageError{"--routing expects consistent or sequential, got '" + r + "'"};
  }
  const io::LoadedMesh a = load_input(args.positional()[0], "A");
  const io::LoadedMesh b = load_input(args.positional()[1], "B");

  const bool quiet = args.has("--quiet");
  pipeline::RunOptions run;
  std::string last_stage;
  double last_fraction = -1;
  run.on_progress = [&](const std::string& stage, double f) {
    if (quiet) return;
    if (stage != last_stage || f >= last_fraction + 0.1 || (f == 1.0 && last_fraction < 1.0)) {
      std::cerr << "polymorph morph: " << stage << ' ' << static_cast<int>(std::lround(100 * f)) << "%\n";
      last_stage = stage;
      last_fraction = f;
    }
  };
  pipeline::MorphResult res = pipeline::run(a.mesh, b.mesh, spec, opt, run);
  if (!quiet && res.stats.contains("warnings"))
    for (const auto& w : res.stats["warnings"]) std::cerr << "polymorph morph: warning: " << w.get<std::string>() << '\n';
  if (!res.invariants.ok()) {
    std::cout << res.stats.dump(2) << '\n';
    throw Error(ErrorCode::kInternal, "the merged mesh breaks an invariant: " + res.invariants.problem);
  }

  const auto t0 = std::chrono::steady_clock::now();
  if (!quiet) std::cerr << "polymorph morph: export 0%\n";
  exporter::MorphGlbOptions glb;
  const std::string bytes = exporter::write_morph_glb(res.merged, glb);
  io::write_file(out, bytes);
  res.stats["timings_ms"]["export"] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  res.stats["output"] = {{"glb", out}, {"bytes", bytes.size()}};
  if (!quiet) std::cerr << "polymorph morph: export 100%\n";
  const std::string text = res.stats.dump(2);
  if (args.has("--stats")) io::write_file(args.get("--stats"), text + "\n");
  std::cout << text << '\n';
  return 0;
}

}  // namespace

POLYMORPH_REGISTER_COMMAND(
    morph, "morph", "morph A into B: merged mesh as glTF with a morph target, stats JSON",
    "usage: polymorph morph A B --features F.json -o OUT.glb [--stats STATS.json]\n"
    "                      [--mapping area|mean_value|uniform|harmonic] [--routing consistent|sequential]\n"
    "                      [--threads N] [--quiet]\n\n"
    "Routes the feature net of F.json on meshes A and B, maps every patch pair onto a regular\n"
    "polygon (--mapping, default area), overlays the two triangulations exactly and joins the\n"
    "patches into one merged mesh holding the connectivity of both. Writes OUT.glb (positions\n"
    "on A, a straight-line morph to the positions on B) and prints the stats JSON (also to\n"
    "--stats): patches, merged.vertices, merged.faces, size_ratio, flips, area_error_a,\n"
    "area_error_b, area_distortion, timings_ms per stage, invariants, per_patch.\n"
    "Progress goes to stderr (--quiet silences it). --threads sets the per-patch workers (2).\n"
    "Exit 2 with a message for invalid input (unreadable mesh, bad feature file, meshes that\n"
    "are not homeomorphic, a net that cannot be routed); exit 1 when an invariant fails.\n",
    run_morph);

}  // namespace polymorph::cli
