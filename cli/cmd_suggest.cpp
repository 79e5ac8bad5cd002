// polymorph suggest A B --features F.json [--count N] [--out FILE]: propose more feature pairs
// from the picked ones (correspond/suggest.h); prints the feature file with them appended.

#include <cstdlib>
#include <iostream>

#include "command.h"
#include "inputs.h"
#include "polymorph/correspond/suggest.h"
#include "polymorph/io/gltf.h"
#include "polymorph/io/load.h"

namespace polymorph::cli {
namespace {

int run_suggest(const std::vector<std::string>& argv) {
  Args args(argv, {"--features", "--count", "--out", "--threads"}, {"--compact"});
  if (args.positional().size() != 2) throw UsageError{"expected two mesh files A and B"};
  if (!args.has("--features")) throw UsageError{"--features F.json is required"};
  correspond::SuggestOptions opt;
  if (args.has("--count")) opt.count = int_flag(args, "--count", 1, correspond::kMaxSuggestions);
  if (args.has("--threads")) opt.threads = int_flag(args, "--threads", 1, 64);
  const nlohmann::json features = load_feature_json(args.get("--features"));
  const FeatureSpec spec = parse_features(features);  // a bad file fails before the meshes load
  const io::LoadedMesh a = load_input(args.positional()[0], "A");
  const io::LoadedMesh b = load_input(args.positional()[1], "B");
  const correspond::SuggestResult r = correspond::suggest_pairs(a.mesh, b.mesh, spec, opt);
  for (const std::string& w : r.warnings) std::cerr << "polymorph suggest: warning: " << w << '\n';
  const std::string out = correspond::suggestion_document(features, r).dump(args.has("--compact") ? -1 : 2);
  if (args.has("--out")) {
    io::write_file(args.get("--out"), out + "\n");
  } else {
    std::cout << out << '\n';
  }
  return 0;
}

}  // namespace

POLYMORPH_REGISTER_COMMAND(
    suggest, "suggest", "propose more feature pairs from the picked ones (feature file JSON)",
    "usage: polymorph suggest A B --features F.json [--count N] [--out FILE] [--threads T] [--compact]\n\n"
    "Aligns B to A from the feature pairs of F.json (>= 3 pairs: their rotation, translation and\n"
    "scale; fewer, none included: the principal axes of both meshes with their sign flips, each\n"
    "refined by ICP, the best fit kept), warps A onto B (a smooth field through the picked pairs,\n"
    "refined by closest points) and proposes N more pairs (default 8, at most 1000) spread over A\n"
    "(farthest from the picked features and from each other), each partner the closest point of\n"
    "the warped A on B, snapped to vertices. A vertex a feature uses is never suggested.\n"
    "Prints (or writes to --out) F.json with the pairs appended to \"features\" (vertex ids), plus\n"
    "\"suggestions\": [{\"feature\", \"a\": {\"vertex\", \"point\"}, \"b\": {...}, \"confidence\"}] (0..1)\n"
    "and \"alignment\": {\"method\" (pairs or principal_axes_icp), \"rms\", \"scale\", \"rotation\",\n"
    "\"translation\", \"rotation_degrees\", \"pairs\", \"candidates\", \"nonrigid\"} (B onto A). The\n"
    "output is a feature file: `polymorph morph A B --features` takes it as it is (drop the pairs\n"
    "you do not want first). On genus 1, about 20 pairs in all let --complete-net cut the handle.\n"
    "Exit 2 for invalid input (unreadable mesh, bad feature file, --count out of range).\n",
    run_suggest);

}  // namespace polymorph::cli
