#pragma once
// Test helper: reads back the .glb files polymorph writes (JSON chunk, BIN chunk, float accessors)
// and runs the Khronos glTF-Validator (tests/tools, npm) on bytes.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace polymorph::test {

struct Glb {
  nlohmann::json doc;
  std::string bin;

  static Glb parse(const std::string& bytes) {
    auto u32 = [&](size_t off) {
      std::uint32_t v;
      if (off + 4 > bytes.size()) throw std::runtime_error("glb truncated");
      std::memcpy(&v, bytes.data() + off, 4);
      return v;
    };
    if (u32(0) != 0x46546C67u || u32(4) != 2 || u32(8) != bytes.size()) throw std::runtime_error("bad glb header");
    const std::uint32_t jlen = u32(12);
    if (u32(16) != 0x4E4F534Au) throw std::runtime_error("first chunk is not JSON");
    Glb g;
    g.doc = nlohmann::json::parse(bytes.substr(20, jlen));
    const size_t boff = 20 + jlen;
    if (boff < bytes.size()) {
      const std::uint32_t blen = u32(boff);
      if (u32(boff + 4) != 0x004E4942u) throw std::runtime_error("second chunk is not BIN");
      g.bin = bytes.substr(boff + 8, blen);
    }
    return g;
  }

  /// Float accessor as rows of its component count.
  std::vector<std::vector<float>> floats(int accessor) const {
    const auto& acc = doc["accessors"][static_cast<size_t>(accessor)];
    if (acc["componentType"] != 5126) throw std::runtime_error("not a float accessor");
    const std::string type = acc["type"];
    const size_t comps = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : 4;
    const auto& view = doc["bufferViews"][acc["bufferView"].get<size_t>()];
    const size_t off = view.value("byteOffset", size_t{0}) + acc.value("byteOffset", size_t{0});
    const size_t count = acc["count"];
    std::vector<std::vector<float>> rows(count, std::vector<float>(comps));
    for (size_t i = 0; i < count; ++i) std::memcpy(rows[i].data(), bin.data() + off + i * comps * 4, comps * 4);
    return rows;
  }
  std::vector<std::uint32_t> indices(int accessor) const {
    const auto& acc = doc["accessors"][static_cast<size_t>(accessor)];
    const auto& view = doc["bufferViews"][acc["bufferView"].get<size_t>()];
    const size_t off = view.value("byteOffset", size_t{0}) + acc.value("byteOffset", size_t{0});
    std::vector<std::uint32_t> out(acc["count"].get<size_t>());
    if (acc["componentType"] != 5125) throw std::runtime_error("indices are not uint32");
    std::memcpy(out.data(), bin.data() + off, out.size() * 4);
    return out;
  }
};

inline std::string run_capture(const std::string& cmd, int* status) {
  std::string out;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run " + cmd);
  char buf[4096];
  size_t k;
  while ((k = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, k);
  const int rc = pclose(p);
  *status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  return out;
}

/// The validator's summary {"errors", "warnings", "infos", "messages"} for `bytes`. Installs the
/// npm package into tests/tools on first use (npm ci under a lock, so parallel tests share it).
inline nlohmann::json validate_gltf(const std::string& bytes, const std::string& name) {
  const std::string tools = std::string(POLYMORPH_SOURCE_DIR) + "/tests/tools";
  int st = 0;
  const std::string install = "cd '" + tools +
                              "' && flock /tmp/polymorph_tests_tools_npm.lock sh -c 'test -d node_modules/gltf-validator || npm ci "
                              "--no-audit --no-fund --silent' 2>&1";
  const std::string log = run_capture(install, &st);
  if (st != 0) throw std::runtime_error("npm ci in tests/tools failed: " + log);
  const auto path = std::filesystem::temp_directory_path() /
                    ("polymorph_" + std::to_string(::getpid()) + "_" + name + ".glb");
  {
    std::ofstream f(path, std::ios::binary);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  const std::string out = run_capture("node '" + tools + "/validate_gltf.mjs' '" + path.string() + "'", &st);
  std::filesystem::remove(path);
  if (st != 0 && st != 1) throw std::runtime_error("validator failed to run: " + out);
  return nlohmann::json::parse(out);
}

}  // namespace polymorph::test
