// polymorph decompose A B --features F.json [--out patches.json]: route the net and cut both
// meshes into corresponding patches.

#include <fstream>
#include <iostream>

#include "command.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/io/load.h"

namespace polymorph::cli {
namespace {

int run_decompose(const std::vector<std::string>& argv) {
  Args args(argv, {"--features", "--out", "--routing"}, {"--complete-net"});
  if (args.positional().size() != 2) throw UsageError{"expected two mesh files A and B"};
  if (!args.has("--features")) throw UsageError{"--features F.json is required"};
  nlohmann::json fj;
  std::string text;
  try {
    text = io::read_file(args.get("--features"));
  } catch (const Error& e) {  // a feature file that cannot be read is bad input (exit 2)
    throw Error(ErrorCode::kInvalidFeatures, std::string("feature file: ") + e.what());
  }
  try {
    fj = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw Error(ErrorCode::kInvalidFeatures, args.get("--features") + ": not valid JSON: " + e.what());
  }
  FeatureSpec spec = parse_features(fj);
  if (args.has("--routing")) {
    const std::string r = args.get("--routing");
    if (r == "consistent") spec.options.routing = Routing::kConsistent;
    else if (r == "sequential") spec.options.routing = Routing::kSequential;
    else throw UsageError{"--routing expects consistent or sequential, got '" + r + "'"};
  }
  if (args.has("--complete-net")) spec.options.complete_net = true;
  const io::LoadedMesh a = io::load_mesh_file(args.positional()[0]);
  const io::LoadedMesh b = io::load_mesh_file(args.positional()[1]);
  const Decomposition d = decompose(a.mesh, b.mesh, spec);
  for (const std::string& w : d.warnings) std::cerr << "polymorph decompose: warning: " << w << '\n';
  const std::string out = summary_json(d).dump();
  if (args.has("--out")) {
    std::ofstream f(args.get("--out"), std::ios::binary);
    if (!f) throw Error(ErrorCode::kIoError, "cannot write " + args.get("--out"));
    f << out << '\n';
    if (!f) throw Error(ErrorCode::kIoError, "cannot write " + args.get("--out"));
  } else {
    std::cout << out << '\n';
  }
  return 0;
}

}  // namespace

POLYMORPH_REGISTER_COMMAND(decompose, "decompose", "route a feature net and cut both meshes into patches",
                           "usage: polymorph decompose A B --features F.json [--out patches.json] [--routing consistent|sequential]\n"
                           "                          [--complete-net]\n\n"
                           "Routes the feature net of F.json on meshes A and B and prints (or writes to --out)\n"
                           "{\"patches\": [{\"chains\": [...], \"reversed\": [...], \"faces_a\": n, \"faces_b\": n}, ...],\n"
                           " \"face_patch_a\": [...], \"face_patch_b\": [...], \"warnings\": [...]}.\n"
                           "Patch boundaries run counter-clockwise (patch on the left); \"reversed\" marks sides\n"
                           "walked from a chain's second feature to its first. --routing overrides options.routing.\n"
                           "Exit 2 with the error message for an invalid net.\n",
                           run_decompose);

}  // namespace polymorph::cli
