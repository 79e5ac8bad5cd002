#pragma once
// Replays the inputs a fuzzer once failed on (tests/fuzz/regressions/<harness>/) through the
// harness's own LLVMFuzzerTestOneInput, renamed when the harness source is included:
//   #define LLVMFuzzerTestOneInput fuzz_features_one_input
//   #include "../fuzz/harness_features.cpp"
// A harness aborts on a bug, so a regression that comes back fails the test.

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace polymorph::test {

/// The files of tests/fuzz/regressions/<harness>/ in name order (empty when there are none).
inline std::vector<std::filesystem::path> regression_inputs(const std::string& harness) {
  std::vector<std::filesystem::path> out;
  const auto dir = std::filesystem::path(POLYMORPH_SOURCE_DIR) / "tests/fuzz/regressions" / harness;
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return out;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Runs one_input on every regression input of `harness`; returns how many ran.
template <class F>
int replay_regressions(const std::string& harness, F one_input) {
  int n = 0;
  for (const auto& p : regression_inputs(harness)) {
    const std::string bytes = slurp(p);
    one_input(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    ++n;
  }
  return n;
}

}  // namespace polymorph::test
