// polymorph morph A B --features F.json -o OUT.glb: the whole morph (decompose, map, overlay,
// checks) written as a glTF with a straight-line morph target, stats JSON on stdout.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <iostream>
#include <optional>

#include <time.h>

#include "command.h"
#include "polymorph/export/draco.h"
#include "polymorph/export/gltf.h"
#include "polymorph/export/texture.h"
#include "polymorph/io/gltf.h"
#include "polymorph/io/load.h"
#include "polymorph/morph/attributes.h"
#include "polymorph/morph/self_intersection.h"
#include "polymorph/morph/trajectory.h"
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

// The base color texture of one input: the image given by --texture-a/-b, else the one a glTF
// input's material uses (embedded, or a file beside a .gltf). nullopt when there is none.
struct InputTexture {
  std::string name;  // what the stats report
  exporter::TextureImage image;
};

std::optional<InputTexture> input_texture(const std::string& mesh_path, const std::string& flag_value, const char* which,
                                          nlohmann::json* warnings) {
  namespace fs = std::filesystem;
  auto image_file = [&](const fs::path& file, const std::string& what) {
    std::string bytes;
    try {
      bytes = io::read_file(file.string());
    } catch (const Error& e) {
      throw Error(ErrorCode::kInvalidArgument, what + ": " + e.what());
    }
    const std::string mime = exporter::sniff_image_mime(bytes);
    if (mime.empty()) throw Error(ErrorCode::kInvalidArgument, what + ": " + file.string() + " is neither PNG nor JPEG");
    return exporter::TextureImage{std::move(bytes), mime};
  };
  if (!flag_value.empty())
    return InputTexture{fs::path(flag_value).filename().string(),
                        image_file(flag_value, std::string(which[0] == 'A' ? "--texture-a" : "--texture-b"))};
  const std::string ext = fs::path(mesh_path).extension().string();
  const bool glb = ext == ".glb" || ext == ".GLB", gltf = ext == ".gltf" || ext == ".GLTF";
  if (!glb && !gltf) return std::nullopt;
  const auto tex = exporter::find_base_color_texture(io::read_file(mesh_path), glb);
  if (!tex) return std::nullopt;
  if (!tex->problem.empty()) {
    warnings->push_back(std::string("mesh ") + which + ": texture " + tex->name + " not used: " + tex->problem);
    return std::nullopt;
  }
  if (!tex->uri.empty()) {
    // A file beside the .gltf: relative, inside its folder (the mesh reader's rule).
    const fs::path rel(tex->uri);
    bool inside = !rel.is_absolute() && tex->uri.find(':') == std::string::npos;
    for (const auto& part : rel)
      if (part == "..") inside = false;
    if (!inside) throw Error(ErrorCode::kExternalUri, std::string("mesh ") + which + ": texture URI '" + tex->uri + "' is refused");
    return InputTexture{tex->name, image_file(fs::path(mesh_path).parent_path() / rel, std::string("mesh ") + which + " texture")};
  }
  return InputTexture{tex->name, tex->data};
}

// A positive integer flag value in [lo, hi].
int int_flag(const Args& args, const std::string& flag, int lo, int hi) {
  const std::string t = args.get(flag);
  char* end = nullptr;
  const long n = std::strtol(t.c_str(), &end, 10);
  if (end == t.c_str() || *end != '\0' || n < lo || n > hi)
    throw UsageError{flag + " expects " + std::to_string(lo) + ".." + std::to_string(hi) + ", got '" + t + "'"};
  return static_cast<int>(n);
}

// Wall and CPU time (all threads of the process) of a stage, in ms, for timings_ms / cpu_ms.
struct StageClock {
  std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
  double cpu = cpu_now();
  static double cpu_now() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
  }
  void record(nlohmann::json& stats, const std::string& stage) const {
    stats["timings_ms"][stage] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall).count();
    stats["cpu_ms"][stage] = cpu_now() - cpu;
  }
};

int run_morph(const std::vector<std::string>& argv) {
  Args args(argv,
            {"--features", "-o", "--out", "--stats", "--mapping", "--align", "--routing", "--threads", "--frames", "--frames-dir",
             "--frames-format", "--keyframes", "--draco", "--check-self-intersections", "--texture-a", "--texture-b"},
            {"--quiet", "--complete-net"});
  if (args.positional().size() != 2) throw UsageError{"expected two mesh files A and B"};
  if (!args.has("--features")) throw UsageError{"--features F.json is required"};
  const std::string out = args.has("-o") ? args.get("-o") : args.get("--out");
  if (out.empty()) throw UsageError{"-o OUT.glb is required"};

  pipeline::PipelineOptions opt;
  opt.mapping.method = parse_mapping_method(args.get("--mapping", "area"));
  if (args.has("--align")) opt.align.method = parse_align_method(args.get("--align"));
  if (args.has("--threads")) {
    const std::string t = args.get("--threads");
    char* end = nullptr;
    const long n = std::strtol(t.c_str(), &end, 10);
    if (end == t.c_str() || *end != '\0' || n < 1 || n > 64) throw UsageError{"--threads expects 1..64, got '" + t + "'"};
    opt.threads = static_cast<int>(n);
  }
  FeatureSpec spec = load_features(args.get("--features"));
  // Trajectories, easing and falloff from the same file (morph/trajectory.h); checked before the
  // long stages so a bad entry fails fast.
  const nlohmann::json feature_doc = nlohmann::json::parse(io::read_file(args.get("--features")));
  const morph::TrajectorySettings traj_settings =
      morph::parse_trajectory_settings(feature_doc, static_cast<int>(spec.features.size()));
  const morph::WeightOptions weight_opt = morph::parse_weight_options(feature_doc);
  const int frames = args.has("--frames") ? int_flag(args, "--frames", 2, 100000) : 0;
  if (frames && !args.has("--frames-dir")) throw UsageError{"--frames N needs --frames-dir DIR"};
  const std::string frames_format = args.get("--frames-format", "glb");
  if (frames_format != "glb" && frames_format != "obj") throw UsageError{"--frames-format expects glb or obj"};
  const int keyframes = args.has("--keyframes") ? int_flag(args, "--keyframes", 2, 1000) : 0;
  const int si_samples = args.has("--check-self-intersections") ? int_flag(args, "--check-self-intersections", 2, 10000) : 0;
  if (args.has("--complete-net")) spec.options.complete_net = true;
  if (args.has("--routing")) {
    const std::string r = args.get("--routing");
    if (r == "consistent") spec.options.routing = Routing::kConsistent;
    else if (r == "sequential") spec.options.routing = Routing::kSequential;
    else throw UsageError{"--routing expects consistent or sequential, got '" + r + "'"};
  }
  const StageClock load_clock;
  // A and B load on two threads; A's error wins when both fail, as if loaded one by one.
  auto b_future = std::async(std::launch::async, [&] { return load_input(args.positional()[1], "B"); });
  std::optional<io::LoadedMesh> a_loaded;
  try {
    a_loaded = load_input(args.positional()[0], "A");
  } catch (...) {
    try {
      b_future.get();
    } catch (...) {
    }
    throw;
  }
  const io::LoadedMesh a = std::move(*a_loaded);
  const io::LoadedMesh b = b_future.get();
  nlohmann::json texture_warnings = nlohmann::json::array();
  const auto tex_a = input_texture(args.positional()[0], args.get("--texture-a", ""), "A", &texture_warnings);
  const auto tex_b = input_texture(args.positional()[1], args.get("--texture-b", ""), "B", &texture_warnings);
  nlohmann::json load_stats;
  load_clock.record(load_stats, "load");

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
  // Both meshes (read, parse, validate) and the textures.
  res.stats["timings_ms"]["load"] = load_stats["timings_ms"]["load"];
  res.stats["cpu_ms"]["load"] = load_stats["cpu_ms"]["load"];
  for (const auto& w : texture_warnings) res.stats["warnings"].push_back(w);
  if (!quiet && res.stats.contains("warnings"))
    for (const auto& w : res.stats["warnings"]) std::cerr << "polymorph morph: warning: " << w.get<std::string>() << '\n';
  if (!res.invariants.ok()) {
    std::cout << res.stats.dump(2) << '\n';
    throw Error(ErrorCode::kInternal, "the merged mesh breaks an invariant: " + res.invariants.problem);
  }

  StageClock tt;
  const morph::TrajectoryWeights weights = morph::compute_trajectory_weights(res.merged, weight_opt);
  tt.record(res.stats, "trajectory_weights");
  tt = StageClock();
  const morph::Trajectories traj = morph::compute_trajectories(res.merged, weights, traj_settings);
  tt.record(res.stats, "trajectories");
  res.stats["trajectories"] = {{"entries", traj_settings.features.size()},
                               {"easing", traj.easing.to_string()},
                               {"uniform_timing", traj.uniform_timing()}};
  // Carried normals/colors/UVs when an input has per-corner attributes (else computed normals).
  const SurfaceMesh& ma = res.decomposition.mesh_a;
  const SurfaceMesh& mb = res.decomposition.mesh_b;
  std::optional<morph::MorphAttributes> attrs;
  // Textures: one shared image (equal bytes) lets UVs interpolate; two different images (or one
  // side without) are both kept, with both UV sets, and cross-fade by t.
  const bool shared_texture = tex_a && tex_b && tex_a->image.bytes == tex_b->image.bytes;
  morph::AttributeOptions attr_opt;
  if (!shared_texture) {
    attr_opt.texture_a = tex_a ? "A:" + tex_a->name : "";
    attr_opt.texture_b = tex_b ? "B:" + tex_b->name : "";
  }
  if (ma.has_corner_normals() || mb.has_corner_normals() || ma.has_corner_uvs() || mb.has_corner_uvs() ||
      ma.has_corner_colors() || mb.has_corner_colors()) {
    tt = StageClock();
    attrs = morph::carry_attributes(res.merged, ma, mb, attr_opt);
    tt.record(res.stats, "attributes");
  }
  nlohmann::json textures = {{"a", tex_a ? nlohmann::json(tex_a->name) : nlohmann::json()},
                             {"b", tex_b ? nlohmann::json(tex_b->name) : nlohmann::json()}};
  if (!tex_a && !tex_b) textures["mode"] = "none";
  else if (!attrs || !attrs->has_uvs()) {
    textures["mode"] = "none";
    textures["reason"] = std::string(ma.has_corner_uvs() ? "B" : "A") + " has no texture coordinates";
    res.stats["warnings"].push_back("textures not used: " + textures["reason"].get<std::string>());
  } else textures["mode"] = attrs->same_texture ? "shared" : "crossfade";
  if (si_samples) {
    tt = StageClock();
    const auto si = morph::check_self_intersections(traj, res.merged.faces, si_samples);
    res.stats["self_intersections"] = morph::self_intersections_json(si);
    tt.record(res.stats, "self_intersections");
  }

  const StageClock export_clock;
  if (!quiet) std::cerr << "polymorph morph: export 0%\n";
  exporter::MorphGlbOptions glb;
  glb.keyframes = keyframes;
  glb.attributes = attrs ? &*attrs : nullptr;
  if (tex_a) glb.texture_a = tex_a->image;
  if (tex_b) glb.texture_b = tex_b->image;
  exporter::MorphGlbInfo glb_info;
  const std::string bytes = exporter::write_morph_glb(res.merged, traj, glb, &glb_info);
  io::write_file(out, bytes);
  nlohmann::json added = nlohmann::json::array();
  for (size_t i = 0; i < res.decomposition.chains.size(); ++i)
    if (res.decomposition.chains[i].added)
      added.push_back({{"chain", i}, {"from", res.decomposition.chains[i].from}, {"to", res.decomposition.chains[i].to}});
  res.stats["added_chains"] = added;
  res.stats["output"] = {{"glb", out}, {"bytes", bytes.size()}, {"mode", glb_info.bezier ? "bezier" : "keyshapes"},
                         {"targets", glb_info.targets}, {"vertices", glb_info.vertices},
                         {"primitives", glb_info.primitives}, {"textures", textures}};
  if (args.has("--draco")) {
    // Small patches share a payload (Draco's per-mesh overhead dominates below a few thousand points).
    exporter::DracoPatchOptions dopt;
    dopt.batch_points = 4096;
    const auto patches = exporter::encode_draco_patches(res.merged, traj, dopt, glb.attributes);
    size_t raw = 0, packed = 0;
    for (const auto& p : patches) {
      raw += p.raw_bytes;
      packed += p.bytes.size();
    }
    const std::string frames_bytes = exporter::stream_frames(patches);
    io::write_file(args.get("--draco"), frames_bytes);
    res.stats["output"]["draco"] = {{"path", args.get("--draco")}, {"bytes", frames_bytes.size()}, {"payload_bytes", packed},
                                    {"raw_float32_bytes", raw}, {"ratio", raw ? static_cast<double>(packed) / static_cast<double>(raw) : 0.0},
                                    {"frames", patches.size()}, {"patches", res.stats["patches"]}};
  }
  if (frames) {
    const std::filesystem::path dir = args.get("--frames-dir");
    std::filesystem::create_directories(dir);
    for (int i = 0; i < frames; ++i) {
      const auto pos = traj.positions(static_cast<double>(i) / (frames - 1));
      char name[32];
      std::snprintf(name, sizeof name, "frame_%04d.%s", i, frames_format.c_str());
      io::write_file((dir / name).string(), frames_format == "obj" ? exporter::write_obj(pos, res.merged.faces)
                                                                   : exporter::write_static_glb(pos, res.merged.faces, name));
    }
    res.stats["output"]["frames"] = {{"dir", dir.string()}, {"count", frames}, {"format", frames_format}};
  }
  export_clock.record(res.stats, "export");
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
    "                      [--mapping area|mean_value|uniform|harmonic] [--align vertices|none]\n"
    "                      [--routing consistent|sequential]\n"
    "                      [--threads N] [--quiet] [--keyframes K] [--draco OUT.drc]\n"
    "                      [--frames N --frames-dir DIR [--frames-format glb|obj]]\n"
    "                      [--check-self-intersections K] [--complete-net]\n"
    "                      [--texture-a IMAGE] [--texture-b IMAGE]\n\n"
    "Routes the feature net of F.json on meshes A and B, maps every patch pair onto a regular\n"
    "polygon (--mapping, default area), aligns the two maps (--align vertices, the default, moves\n"
    "interior vertices of A and B onto common points, keeping both maps bijective; none skips it),\n"
    "overlays the two triangulations exactly and joins the\n"
    "patches into one merged mesh holding the connectivity of both. Writes OUT.glb (positions\n"
    "on A, a straight-line morph to the positions on B) and prints the stats JSON (also to\n"
    "--stats): patches, merged.vertices, merged.faces, size_ratio, flips, area_error_a,\n"
    "area_error_b, area_distortion, timings_ms per stage, invariants, per_patch.\n"
    "Progress goes to stderr (--quiet silences it). --threads sets the per-patch workers (2).\n"
    "Trajectories: the feature file's \"trajectories\" ([{feature, tangent_a, tangent_b, start, end}])\n"
    "and options.easing / tangent_blend / falloff give every merged vertex a cubic Bezier; the glTF\n"
    "plays it with three exact Bezier morph targets, or K key shapes (--keyframes K, default 16 when\n"
    "timing differs per feature). --draco writes the Draco stream (PMPF frames; patches under\n"
    "4096 points together share a frame; proto/stream-frames.md). --frames writes N static frames. --check-self-intersections K\n"
    "reports in the stats whether the surface crosses itself at K sampled times (and where).\n"
    "Textures: a glTF input's base color texture (embedded, or a file beside the .gltf) is kept;\n"
    "--texture-a/-b IMAGE (PNG or JPEG) give or replace one (e.g. for OBJ inputs with UVs). One\n"
    "image for both: the UVs interpolate. Two different images: the .glb keeps both (two\n"
    "materials, both UV sets) and cross-fades them by t; stats output.textures says which.\n"
    "--complete-net adds the chains the net needs (features alone suffice: at least 3 on genus 0,\n"
    "about 20 well spread on genus 1); the stats list them under \"added_chains\".\n"
    "Exit 2 with a message for invalid input (unreadable mesh, bad feature file, meshes that\n"
    "are not homeomorphic, a net that cannot be routed); exit 1 when an invariant fails.\n",
    run_morph);

}  // namespace polymorph::cli
