// polymorph info MESH: loads, welds and validates a mesh and prints what was found as JSON.

#include <cmath>
#include <iostream>

#include "command.h"
#include "polymorph/io/load.h"

namespace polymorph::cli {
namespace {

const char* kUsage =
    "usage: polymorph info MESH [--tolerance T] [--no-weld] [--format F] [--compact]\n"
    "\n"
    "Loads MESH (.glb, .gltf, .obj, .off, .ply), welds vertices with equal positions and prints one\n"
    "JSON object: vertices, faces, edges, genus, closed, manifold, oriented, components, euler,\n"
    "boundary_edges, boundary_loops, area, bbox {min, max}, welded_vertices, unreferenced_vertices,\n"
    "raw_vertices, source_faces, format, usable, problems [{code, message, details}].\n"
    "vertices and faces count the welded triangle mesh; raw_vertices and source_faces what the\n"
    "file holds (unreferenced vertices, polygons before triangulation).\n"
    "\n"
    "options:\n"
    "  --tolerance T  also merge vertices closer than T (absolute distance; default 0: exact)\n"
    "  --no-weld      keep the file's vertices as they are (glTF seams stay open)\n"
    "  --format F     glb, gltf, obj, off or ply (default: from the file name)\n"
    "  --compact      one line of JSON instead of indented output\n"
    "\n"
    "exit codes: 0 the mesh can be morphed; 2 it cannot (problems listed, the first also on\n"
    "stderr) or the file cannot be read; 1 internal error.\n";

int run_info(const std::vector<std::string>& argv) {
  Args args(argv, {"--tolerance", "--format"}, {"--no-weld", "--compact"});
  if (args.positional().size() != 1) throw UsageError{"expected exactly one MESH argument"};
  io::LoadOptions opt;
  if (args.has("--tolerance")) {
    const std::string t = args.get("--tolerance");
    size_t used = 0;
    double tol = -1;
    try {
      tol = std::stod(t, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != t.size() || !(tol >= 0) || !std::isfinite(tol))
      throw UsageError{"--tolerance needs a non-negative number, got '" + t + "'"};
    opt.weld.tolerance = tol;
  }
  if (args.has("--no-weld")) opt.weld.weld = false;
  if (args.has("--format")) opt.format = io::format_from_name(args.get("--format"));
  const std::string& path = args.positional()[0];
  io::MeshInspection info;
  try {
    info = io::inspect_mesh_file(path, opt);
  } catch (const Error& e) {
    if (e.code() != ErrorCode::kIoError) throw;
    // An unreadable file is bad input for `info` (exit 2), not an internal error.
    std::cerr << "polymorph info: error [" << error_code_name(e.code()) << "]: " << e.what() << '\n';
    return 2;
  }
  nlohmann::json j = info.to_json();
  j["file"] = path;
  std::cout << j.dump(args.has("--compact") ? -1 : 2) << '\n';
  if (!info.report.usable()) {
    const MeshProblem& p = info.report.problems.front();
    std::cerr << "polymorph info: " << path << " cannot be morphed: [" << error_code_name(p.code) << "] " << p.message;
    if (info.report.problems.size() > 1) std::cerr << " (and " << info.report.problems.size() - 1 << " more problems)";
    std::cerr << '\n';
    return 2;
  }
  return 0;
}

}  // namespace

POLYMORPH_REGISTER_COMMAND(info, "info", "load, weld and validate a mesh; print counts, genus, problems as JSON",
                           kUsage, run_info);

}  // namespace polymorph::cli
