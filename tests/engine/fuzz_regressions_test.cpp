// Replays every input the fuzzers once failed on (tests/fuzz/regressions/<harness>/) through
// the harness code itself: each must now give a result or a polymorph::Error, never a crash, a
// hang or a broken invariant (run under ASan/UBSan in scripts/test). The HTTP handler's
// inputs are replayed by tests/server/server_fuzz_regressions_test.cpp.

#include <gtest/gtest.h>

#include "../fuzz/replay.h"
#include "polymorph/io/load.h"

#define LLVMFuzzerTestOneInput fuzz_mesh_formats_one_input
#include "../fuzz/harness_mesh_formats.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_features_one_input
#include "../fuzz/harness_features.cpp"
#undef LLVMFuzzerTestOneInput

namespace fs = std::filesystem;
using namespace polymorph;

TEST(FuzzRegressions, MeshFormatsInputsAreHandled) {
  const auto inputs = test::regression_inputs("mesh_formats");
  if (inputs.empty()) GTEST_SKIP() << "no mesh_formats regression inputs";
  static constexpr io::MeshFormat kFormats[] = {io::MeshFormat::kAuto, io::MeshFormat::kObj, io::MeshFormat::kOff,
                                                io::MeshFormat::kPly, io::MeshFormat::kGlb, io::MeshFormat::kGltf};
  for (const auto& path : inputs) {
    const std::string bytes = test::slurp(path);
    if (bytes.empty()) continue;
    fuzz_mesh_formats_one_input(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    io::LoadOptions opt;
    opt.format = kFormats[static_cast<unsigned char>(bytes[0]) % 6];
    try {
      auto m = io::load_mesh(std::string_view(bytes).substr(1), opt);
      EXPECT_GT(m.mesh.n_faces(), 0u) << path;
    } catch (const Error& e) {
      EXPECT_FALSE(std::string(e.what()).empty()) << path;
    }
  }
  RecordProperty("inputs", static_cast<int>(inputs.size()));
}

TEST(FuzzRegressions, FeatureFileInputsAreHandled) {
  const int n = test::replay_regressions("features", fuzz_features_one_input);
  if (n == 0) GTEST_SKIP() << "no features regression inputs";
  RecordProperty("inputs", n);
}
