// polymorph path MESH --from I --to J: the shortest edge path between two vertices (chain preview).

#include <iostream>

#include "command.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/io/load.h"

namespace polymorph::cli {
namespace {

int parse_id(const std::string& flag, const std::string& s) {
  size_t used = 0;
  long v = -1;
  try {
    v = std::stol(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || s.empty()) throw UsageError{flag + " expects a vertex id, got '" + s + "'"};
  if (v < 0 || v > 2147483647L) throw Error(ErrorCode::kIndexOutOfRange, flag + " " + s + " is out of range");
  return static_cast<int>(v);
}

int run_path(const std::vector<std::string>& argv) {
  Args args(argv, {"--from", "--to"});
  if (args.positional().size() != 1) throw UsageError{"expected one mesh file"};
  if (!args.has("--from") || !args.has("--to")) throw UsageError{"--from and --to are required"};
  const int from = parse_id("--from", args.get("--from")), to = parse_id("--to", args.get("--to"));
  const io::LoadedMesh lm = io::load_mesh_file(args.positional()[0]);
  const int nv = static_cast<int>(lm.mesh.n_vertices());
  for (auto [flag, id] : {std::pair<const char*, int>{"--from", from}, {"--to", to}})
    if (id >= nv)
      throw Error(ErrorCode::kIndexOutOfRange,
                  std::string(flag) + " " + std::to_string(id) + " is out of range (the mesh has " + std::to_string(nv) + " vertices)");
  const PathFinder pf(lm.mesh);
  const PathResult r = pf.shortest_path(from, to);
  if (!r.found())
    throw Error(ErrorCode::kRoutingFailed, "no path from vertex " + std::to_string(from) + " to vertex " + std::to_string(to) +
                                               " (they are in different components)");
  nlohmann::json j;
  j["vertices"] = nlohmann::json::array();
  for (Vertex v : r.vertices) j["vertices"].push_back(v.idx());
  j["length"] = r.length;
  std::cout << j.dump() << '\n';
  return 0;
}

}  // namespace

POLYMORPH_REGISTER_COMMAND(path, "path", "shortest edge path between two vertices (chain preview)",
                           "usage: polymorph path MESH --from I --to J\n\n"
                           "Prints {\"vertices\": [I, ..., J], \"length\": L}: the shortest edge path (Euclidean\n"
                           "edge lengths) between vertices I and J of the loaded (welded) mesh.\n"
                           "Exit 2 when an id is out of range or no path exists.\n",
                           run_path);

}  // namespace polymorph::cli
