// The bad-input corpus of the CLI: every case runs `polymorph` on a broken mesh, feature file or
// argument and must exit 2 (bad input; never 1 = internal error, never a crash) with a message
// on stderr that names the element at fault.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "fixtures.h"

namespace fs = std::filesystem;
using polymorph::test::shared_data;

namespace {

struct CliOutcome {
  int exit_code = -1;
  std::string out, err;
};

/// A folder for this test's generated inputs.
const fs::path& work_dir() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("polymorph-cli-bad-input-" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

std::string write_file(const std::string& name, const std::string& text) {
  const fs::path p = work_dir() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

CliOutcome run(const std::string& args) {
  const fs::path err = work_dir() / "stderr.txt";
  CliOutcome r;
  FILE* p = popen((std::string(POLYMORPH_CLI) + " " + args + " 2>" + err.string()).c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = slurp(err);
  return r;
}

const std::string kTet = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
const std::string kSixFeatures =
    R"([{"a": 0, "b": 0}, {"a": 10, "b": 10}, {"a": 20, "b": 20}, {"a": 30, "b": 30}, {"a": 40, "b": 40}, {"a": 50, "b": 50}])";

struct CliCase {
  std::string name;
  std::string args;   ///< {SPOT} {BLUB} {BOB} {OPEN} {F} (the case's feature file) {M} (the case's mesh)
  std::string features;  ///< written to {F} when not empty
  std::string mesh;      ///< written to {M}.obj when not empty
  std::string names;     ///< stderr must contain this (the element at fault)
};

std::ostream& operator<<(std::ostream& os, const CliCase& c) { return os << c.name; }

std::string features_file(const std::string& feats, const std::string& chains) {
  return R"({"features": )" + feats + R"(, "chains": )" + chains + "}";
}

std::vector<CliCase> cli_cases() {
  const std::string morph = "morph {SPOT} {BLUB} --features {F} -o " + (work_dir() / "out.glb").string();
  const std::string decompose = "decompose {SPOT} {BLUB} --features {F}";
  return {
      // commands and arguments
      {"UnknownCommand", "frobnicate", "", "", "'frobnicate'"},
      {"UnknownOption", "info --colour red {SPOT}", "", "", "--colour"},
      {"MissingArgument", "info", "", "", "MESH"},
      {"MorphWithoutFeatures", "morph {SPOT} {BLUB} -o x.glb", "", "", "--features"},
      {"MorphThreadsZero", morph + " --threads 0", features_file(kSixFeatures, "[]"), "", "--threads"},
      {"DecomposeBadRouting", decompose + " --routing fastest", features_file(kSixFeatures, "[]"), "", "--routing"},
      {"InfoNegativeTolerance", "info --tolerance -1 {SPOT}", "", "", "--tolerance"},
      {"PathNegativeVertex", "path {SPOT} --from -1 --to 3", "", "", "--from"},
      {"PathHugeVertex", "path {SPOT} --from 0 --to 99999", "", "", "--to 99999"},
      {"PathVertexBeyondInt", "path {SPOT} --from 0 --to 99999999999", "", "", "--to"},
      {"PathVertexNotANumber", "path {SPOT} --from abc --to 3", "", "", "--from"},
      // meshes
      {"MeshMissing", "info " + (work_dir() / "nothing.obj").string(), "", "", "nothing.obj"},
      {"MeshGarbage", "info {M}", "", "garbage garbage garbage\n", "MeshGarbage.obj"},
      {"MeshTruncatedGlb", "info " + write_file("trunc.glb", slurp(shared_data("gltf/khronos/Box.glb")).substr(0, 100)),
       "", "", "truncated"},
      {"MeshIndexOutOfRange", "morph {M} {BLUB} --features {F} -o x.glb", features_file(kSixFeatures, "[]"),
       "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "line 4"},
      {"MeshNaN", "info {M}", "",
       "v 0 0 nan\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n", "vertex 0"},
      {"MeshOpen", "info {OPEN}", "", "", "open_boundary"},
      {"MeshTwoComponents", "info {M}", "",
       kTet + "v 5 0 0\nv 6 0 0\nv 5 1 0\nv 5 0 1\nf 5 7 6\nf 5 6 8\nf 5 8 7\nf 6 7 8\n", "components"},
      {"MeshNonManifoldEdge", "morph {M} {BLUB} --features {F} -o x.glb", features_file(kSixFeatures, "[]"),
       kTet + "v 1 1 1\nf 1 2 5\n", "non_manifold_edge"},
      {"PairNotHomeomorphic", "morph {SPOT} {BOB} --features {F} -o x.glb", features_file(kSixFeatures, "[[0, 1], [1, 2], [2, 0]]"), "",
       "genus"},
      {"PairNotHomeomorphicGenus2", "decompose {BOB} " + shared_data("negative/skull_low_resolution.obj") + " --features {F}",
       features_file(kSixFeatures, "[[0, 1], [1, 2], [2, 0]]"), "", "genus"},
      // feature files
      {"FeaturesMissingFile", "decompose {SPOT} {BLUB} --features " + (work_dir() / "none.json").string(), "", "", "none.json"},
      {"FeaturesNotJson", decompose, "{\"features\": [", "", "not valid JSON"},
      {"FeaturesNotAnObject", decompose, "[1, 2, 3]", "", "(root)"},
      {"FeaturesUnknownField", decompose, R"({"features": [], "colour": "red"})", "", "colour"},
      {"FeaturesWrongType", decompose, features_file(R"([{"a": 0, "b": "top"}])", "[]"), "", "features[0].b"},
      {"FeaturesNegativeId", decompose, features_file(R"([{"a": -4, "b": 0}])", "[]"), "", "features[0].a"},
      {"FeaturesHugeId", decompose, features_file(R"([{"a": 0, "b": 99999999999999}])", "[]"), "", "features[0].b"},
      {"FeaturesIdOutOfRange", decompose, features_file(R"([{"a": 0, "b": 2000000000}])", "[]"), "", "features[0].b"},
      {"FeaturesDuplicated", decompose, features_file(R"([{"a": 5, "b": 0}, {"a": 5, "b": 1}])", "[]"), "", "features[1].a"},
      {"FeaturesPointWrongArity", decompose, features_file(R"([{"a": [0.1, 0.2], "b": 0}])", "[]"), "", "features[0].a"},
      {"FeaturesPointNotFinite", decompose, features_file(R"([{"a": [0.1, 0.2, 1e999], "b": 0}])", "[]"), "", ""},
      {"ChainToItself", decompose, features_file(kSixFeatures, "[[0, 1], [2, 2]]"), "", "chains[1][1]"},
      {"ChainOutOfRange", decompose, features_file(kSixFeatures, "[[0, 6]]"), "", "chains[0][1]"},
      {"ChainJoinedTwice", decompose, features_file(kSixFeatures, "[[0, 1], [1, 0]]"), "", "chains[1]"},
      {"ChainWrongArity", decompose, features_file(kSixFeatures, "[[0, 1, 2]]"), "", "chains[0]"},
      {"LoopTooShort", decompose, R"({"features": )" + kSixFeatures + R"(, "loops": [[0, 1]]})", "", "loops[0]"},
      {"OptionsBadRouting", decompose, R"({"features": [], "options": {"routing": "fastest"}})", "", "options.routing"},
      {"NetFeatureEndsOneChain", decompose, features_file(kSixFeatures, "[[0, 1], [1, 2], [2, 0], [3, 4]]"), "", "features[3]"},
      {"NetNotDiskOnTorus", "decompose {BOB} {BOB} --features {F}", features_file(kSixFeatures, "[[0, 1], [1, 2], [2, 0]]"), "", ""},
      // suggest
      {"SuggestWithoutFeatures", "suggest {SPOT} {BLUB}", "", "", "--features"},
      {"SuggestOneMesh", "suggest {SPOT} --features {F}", features_file(kSixFeatures, "[]"), "", "two mesh files"},
      {"SuggestCountZero", "suggest {SPOT} {BLUB} --features {F} --count 0", features_file(kSixFeatures, "[]"), "", "--count"},
      {"SuggestCountTooMany", "suggest {SPOT} {BLUB} --features {F} --count 1001", features_file(kSixFeatures, "[]"), "", "--count"},
      {"SuggestCountNotANumber", "suggest {SPOT} {BLUB} --features {F} --count many", features_file(kSixFeatures, "[]"), "", "--count"},
      {"SuggestFeatureOutOfRange", "suggest {SPOT} {BLUB} --features {F}", features_file(R"([{"a": 0, "b": 99999}])", "[]"), "",
       "features[0].b"},
      {"SuggestSuggestionsNotAnArray", "suggest {SPOT} {BLUB} --features {F}", R"({"features": [], "suggestions": {}})", "", "suggestions"},
      {"SuggestMeshMissing", "suggest {SPOT} " + (work_dir() / "nothing.obj").string() + " --features {F}", features_file(kSixFeatures, "[]"),
       "", "nothing.obj"},
      {"SuggestFeaturesNotJson", "suggest {SPOT} {BLUB} --features {F}", "{\"features\": [", "", "not valid JSON"},
  };
}

class CliBadInput : public ::testing::TestWithParam<CliCase> {};

TEST_P(CliBadInput, ExitsTwoAndNamesTheElement) {
  CliCase c = GetParam();
  auto expand = [&](std::string s) {
    const std::string feat = c.features.empty() ? "" : write_file(c.name + ".json", c.features);
    const std::string mesh = c.mesh.empty() ? "" : write_file(c.name + ".obj", c.mesh);
    for (auto [k, v] : {std::pair<std::string, std::string>{"{SPOT}", shared_data("genus0/small/spot_dec300.obj")},
                        {"{BLUB}", shared_data("genus0/small/blub_dec300.obj")},
                        {"{BOB}", shared_data("genus1/small/bob_dec300.obj")},
                        {"{OPEN}", shared_data("negative/cube_no_bottom.obj")},
                        {"{F}", feat},
                        {"{M}", mesh}})
      for (size_t at = s.find(k); at != std::string::npos; at = s.find(k, at + v.size())) s.replace(at, k.size(), v);
    return s;
  };
  const CliOutcome r = run(expand(c.args));
  EXPECT_EQ(r.exit_code, 2) << "stdout: " << r.out.substr(0, 500) << "\nstderr: " << r.err;
  EXPECT_FALSE(r.err.empty()) << "no message on stderr";
  if (!c.names.empty()) {
    EXPECT_NE(r.err.find(c.names), std::string::npos) << "stderr should name '" << c.names << "': " << r.err;
  }
  EXPECT_EQ(r.err.find("internal error:"), std::string::npos) << r.err;
}

INSTANTIATE_TEST_SUITE_P(Corpus, CliBadInput, ::testing::ValuesIn(cli_cases()),
                         [](const ::testing::TestParamInfo<CliCase>& i) { return i.param.name; });

}  // namespace
