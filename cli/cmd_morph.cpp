// polymorph morph A B --features F.json -o OUT.glb: the whole morph (decompose, map, overlay,
// checks) written as a glTF with a straight-line morph target, stats JSON on stdout.

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <future>
#include <iostream>
#include <memory>
#include <optional>


#include "command.h"
#include "inputs.h"
#include "polymorph/export/draco.h"
#include "polymorph/export/gltf.h"
#include "polymorph/export/texture.h"
#include "polymorph/io/gltf.h"
#include "polymorph/io/load.h"
#include "polymorph/pipeline/morph.h"
#include "polymorph/pipeline/outputs.h"
#include "polymorph/pipeline/stage_clock.h"

namespace polymorph::cli {
namespace {

// The feature file, parsed once into the request (features, net options, trajectories, falloff).
pipeline::MorphRequest load_request(const std::string& path) {
  return pipeline::parse_morph_request(load_feature_json(path));
}

// The base color texture of one input: the image given by --texture-a/-b, else the one a glTF
// input's material uses (embedded, or a file beside a .gltf). nullopt when there is none.
std::optional<pipeline::InputTexture> input_texture(const std::string& mesh_path, const std::string& flag_value,
                                                    const char* which, std::vector<std::string>* warnings) {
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
    return pipeline::InputTexture{fs::path(flag_value).filename().string(),
                                  image_file(flag_value, std::string(which[0] == 'A' ? "--texture-a" : "--texture-b"))};
  const std::string ext = fs::path(mesh_path).extension().string();
  const bool glb = ext == ".glb" || ext == ".GLB", gltf = ext == ".gltf" || ext == ".GLTF";
  if (!glb && !gltf) return std::nullopt;
  const std::string bytes = io::read_file(mesh_path);
  const auto tex = exporter::find_base_color_texture(bytes, glb);
  if (!tex) return std::nullopt;
  if (tex->problem.empty() && !tex->uri.empty()) {
    // A file beside the .gltf: relative, inside its folder (the mesh reader's rule).
    const fs::path rel(tex->uri);
    bool inside = !rel.is_absolute() && tex->uri.find(':') == std::string::npos;
    for (const auto& part : rel)
      if (part == "..") inside = false;
    if (!inside) throw Error(ErrorCode::kExternalUri, std::string("mesh ") + which + ": texture URI '" + tex->uri + "' is refused");
    return pipeline::InputTexture{tex->name, image_file(fs::path(mesh_path).parent_path() / rel, std::string("mesh ") + which + " texture")};
  }
  // Embedded (or unusable, with a warning): the engine's rule, the same as for an upload.
  return pipeline::gltf_base_color_texture(bytes, glb, which[0], warnings);
}

// A positive integer flag value in [lo, hi].
// What `morph` writes besides the .glb (the request holds everything the engine needs).
struct MorphOutputs {
  std::string glb_path;
  std::string stats_path;
  std::string draco_path;
  int frames = 0;
  std::string frames_dir;
  std::string frames_format = "glb";
  bool quiet = false;
};

// Flags -> the request and the outputs; the feature file is parsed once, before any long stage.
pipeline::MorphRequest parse_request(const Args& args, MorphOutputs& out) {
  if (args.positional().size() != 2) throw UsageError{"expected two mesh files A and B"};
  if (!args.has("--features")) throw UsageError{"--features F.json is required"};
  out.glb_path = args.has("-o") ? args.get("-o") : args.get("--out");
  if (out.glb_path.empty()) throw UsageError{"-o OUT.glb is required"};
  const auto mapping = parse_mapping_method(args.get("--mapping", "area"));
  const AlignMethod align = args.has("--align") ? parse_align_method(args.get("--align")) : AlignOptions{}.method;
  const int threads = args.has("--threads") ? int_flag(args, "--threads", 1, 64) : 0;
  pipeline::MorphRequest req = load_request(args.get("--features"));
  req.pipeline.mapping.method = mapping;
  req.pipeline.align.method = align;
  if (threads) req.pipeline.threads = threads;
  out.frames = args.has("--frames") ? int_flag(args, "--frames", 2, 100000) : 0;
  if (out.frames && !args.has("--frames-dir")) throw UsageError{"--frames N needs --frames-dir DIR"};
  out.frames_dir = args.get("--frames-dir", "");
  out.frames_format = args.get("--frames-format", "glb");
  if (out.frames_format != "glb" && out.frames_format != "obj") throw UsageError{"--frames-format expects glb or obj"};
  if (args.has("--keyframes")) req.output.keyframes = int_flag(args, "--keyframes", 2, 1000);
  req.output.self_intersection_samples =
      args.has("--check-self-intersections") ? int_flag(args, "--check-self-intersections", 2, 10000) : 0;
  if (args.has("--complete-net")) req.spec.options.complete_net = true;
  if (args.has("--interpolation")) {
    const std::string i = args.get("--interpolation");
    if (i != "linear" && i != "rigid" && i != "arap")
      throw UsageError{"--interpolation expects linear, rigid or arap, got '" + i + "'"};
    req.interpolation.mode = morph::parse_interpolation(i);
  }
  if (req.interpolation.mode == morph::Interpolation::kArap && req.output.keyframes > morph::kMaxArapKeyframes)
    throw UsageError{"--keyframes with --interpolation arap takes 2.." + std::to_string(morph::kMaxArapKeyframes)};
  if (args.has("--pose-scale")) {
    if (req.interpolation.mode == morph::Interpolation::kLinear) throw UsageError{"--pose-scale needs --interpolation rigid or arap"};
    req.interpolation.scale = true;
  }
  if (args.has("--routing")) {
    const std::string r = args.get("--routing");
    if (r == "consistent") req.spec.options.routing = Routing::kConsistent;
    else if (r == "sequential") req.spec.options.routing = Routing::kSequential;
    else throw UsageError{"--routing expects consistent or sequential, got '" + r + "'"};
  }
  out.draco_path = args.get("--draco", "");
  out.stats_path = args.get("--stats", "");
  out.quiet = args.has("--quiet");
  return req;
}

struct Inputs {
  io::LoadedMesh a, b;
  nlohmann::json load_stats;
};

// A and B load on two threads; A's error wins when both fail, as if loaded one by one. The
// textures join the request.
Inputs load_inputs(const Args& args, pipeline::MorphRequest& req) {
  const pipeline::StageClock clock;
  const std::string& path_a = args.positional()[0];
  const std::string& path_b = args.positional()[1];
  auto b_future = std::async(std::launch::async, [&] { return load_input(path_b, "B"); });
  std::optional<io::LoadedMesh> a_loaded;
  try {
    a_loaded = load_input(path_a, "A");
  } catch (...) {
    try {
      b_future.get();
    } catch (...) {
    }
    throw;
  }
  Inputs in{std::move(*a_loaded), b_future.get(), nlohmann::json::object()};
  req.texture_a = input_texture(path_a, args.get("--texture-a", ""), "A", &req.warnings);
  req.texture_b = input_texture(path_b, args.get("--texture-b", ""), "B", &req.warnings);
  clock.record(in.load_stats, "load");
  return in;
}

pipeline::MorphRunOptions progress_to_stderr(bool quiet) {
  pipeline::MorphRunOptions run;
  if (quiet) return run;
  auto last_stage = std::make_shared<std::string>();
  auto last_fraction = std::make_shared<double>(-1.0);
  run.on_progress = [last_stage, last_fraction](const std::string& stage, double f) {
    if (stage != *last_stage || f >= *last_fraction + 0.1 || (f == 1.0 && *last_fraction < 1.0)) {
      std::cerr << "polymorph morph: " << stage << ' ' << static_cast<int>(std::lround(100 * f)) << "%\n";
      *last_stage = stage;
      *last_fraction = f;
    }
  };
  return run;
}

// The .glb, the Draco stream and the static frames; fills stats.output.
void write_outputs(pipeline::Morph& m, const MorphOutputs& out) {
  const pipeline::StageClock clock;
  if (!out.quiet) std::cerr << "polymorph morph: export 0%\n";
  const pipeline::GlbOutput glb = pipeline::write_glb(m);
  io::write_file(out.glb_path, glb.bytes);
  std::optional<pipeline::DracoOutput> draco;
  if (!out.draco_path.empty()) {
    draco = pipeline::encode_draco(m);
    io::write_file(out.draco_path, pipeline::draco_stream(*draco));
  }
  nlohmann::json& stats = m.stats["output"] = pipeline::output_stats(m, glb, draco ? &*draco : nullptr);
  stats["glb"] = out.glb_path;
  if (draco) stats["draco"]["path"] = out.draco_path;
  if (out.frames) {
    const std::filesystem::path dir = out.frames_dir;
    std::filesystem::create_directories(dir);
    for (int i = 0; i < out.frames; ++i) {
      const auto pos = pipeline::frame_positions(m, static_cast<double>(i) / (out.frames - 1));
      char name[32];
      std::snprintf(name, sizeof name, "frame_%04d.%s", i, out.frames_format.c_str());
      io::write_file((dir / name).string(), out.frames_format == "obj" ? exporter::write_obj(pos, m.merged.faces)
                                                                       : exporter::write_static_glb(pos, m.merged.faces, name));
    }
    stats["frames"] = {{"dir", dir.string()}, {"count", out.frames}, {"format", out.frames_format}};
  }
  clock.record(m.stats, "export");
  if (!out.quiet) std::cerr << "polymorph morph: export 100%\n";
}

int run_morph(const std::vector<std::string>& argv) {
  Args args(argv,
            {"--features", "-o", "--out", "--stats", "--mapping", "--align", "--routing", "--threads", "--frames", "--frames-dir",
             "--frames-format", "--keyframes", "--draco", "--check-self-intersections", "--texture-a", "--texture-b",
             "--interpolation"},
            {"--quiet", "--complete-net", "--pose-scale"});
  MorphOutputs out;
  pipeline::MorphRequest req = parse_request(args, out);
  const Inputs in = load_inputs(args, req);
  pipeline::Morph m;
  try {
    m = pipeline::run(in.a.mesh, in.b.mesh, req, progress_to_stderr(out.quiet));
  } catch (const Error& e) {
    // A broken invariant still reports what was measured (stdout), then exits 1.
    if (e.details().contains("stats")) std::cout << e.details()["stats"].dump(2) << '\n';
    throw;
  }
  m.stats["timings_ms"]["load"] = in.load_stats["timings_ms"]["load"];
  m.stats["cpu_ms"]["load"] = in.load_stats["cpu_ms"]["load"];
  if (!out.quiet && m.stats.contains("warnings"))
    for (const auto& w : m.stats["warnings"]) std::cerr << "polymorph morph: warning: " << w.get<std::string>() << '\n';
  write_outputs(m, out);
  const std::string text = m.stats.dump(2);
  if (!out.stats_path.empty()) io::write_file(out.stats_path, text + "\n");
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
    "                      [--texture-a IMAGE] [--texture-b IMAGE]\n"
    "                      [--interpolation linear|rigid|arap [--pose-scale]]\n\n"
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
    "--interpolation linear (default) keeps the trajectories above; rigid fits the rotation and\n"
    "translation taking A's features onto B's (Kabsch; --pose-scale also a uniform scale) and moves\n"
    "every vertex with it (slerped rotation, centroid path, its own straight path in the moving\n"
    "frame; needs >= 3 non-collinear features), stored as a cubic Bezier per vertex through the\n"
    "rigid path at t = 1/3 and 2/3 (stats interpolation.bezier_max_deviation). arap (as rigid as\n"
    "possible) turns and stretches every merged triangle from its A shape to its B shape (polar\n"
    "decomposition, rotations consistent across neighbours) and solves the positions by least\n"
    "squares, the features held on their rigid paths (tangents and timing still apply); the output\n"
    "is K solved key shapes (--keyframes K, 2..64, default 17), and stats interpolation.arap gives\n"
    "the solver's figures. Every run reports\n"
    "stats quality: volume_ratio_min (volume(t) over the blend of A's and B's volumes, 17 samples)\n"
    "and its t, flipped_faces_max (faces whose normal opposes both end normals) and its t.\n"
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
