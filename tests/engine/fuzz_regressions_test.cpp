// Replays every input the fuzzers once crashed on (tests/fuzz/regressions/<harness>/): each must
// now give a mesh or a polymorph::Error, never a crash (run under ASan/UBSan in scripts/test).

#include <gtest/gtest.h>

#include <filesystem>

#include "polymorph/io/load.h"

namespace fs = std::filesystem;
using namespace polymorph;

TEST(FuzzRegressions, MeshFormatsInputsAreHandled) {
  const fs::path dir = fs::path(POLYMORPH_SOURCE_DIR) / "tests/fuzz/regressions/mesh_formats";
  if (!fs::exists(dir)) GTEST_SKIP() << "no regression inputs yet";
  static constexpr io::MeshFormat kFormats[] = {io::MeshFormat::kAuto, io::MeshFormat::kObj, io::MeshFormat::kOff,
                                                io::MeshFormat::kPly, io::MeshFormat::kGlb, io::MeshFormat::kGltf};
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string bytes = io::read_file(entry.path().string());
    if (bytes.empty()) continue;
    io::LoadOptions opt;
    opt.format = kFormats[static_cast<unsigned char>(bytes[0]) % 6];
    try {
      auto m = io::load_mesh(std::string_view(bytes).substr(1), opt);
      EXPECT_GT(m.mesh.n_faces(), 0u) << entry.path();
    } catch (const Error& e) {
      EXPECT_FALSE(std::string(e.what()).empty()) << entry.path();
    }
    ++n;
  }
  RecordProperty("inputs", n);
}
