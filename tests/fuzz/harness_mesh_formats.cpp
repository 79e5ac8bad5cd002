// Fuzzes every mesh reader from memory: the first byte picks the format, the rest is the file.
// Any polymorph::Error is an accepted outcome; crashes, hangs, leaks and UB are bugs.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "polymorph/io/load.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using polymorph::io::MeshFormat;
  if (size < 1) return 0;
  static constexpr MeshFormat kFormats[] = {MeshFormat::kAuto, MeshFormat::kObj, MeshFormat::kOff,
                                            MeshFormat::kPly, MeshFormat::kGlb, MeshFormat::kGltf};
  const MeshFormat format = kFormats[data[0] % 6];
  std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    polymorph::io::LoadOptions opt;
    opt.format = format;
    auto loaded = polymorph::io::load_mesh(bytes, opt);
    (void)loaded;
  } catch (const polymorph::Error&) {
  }
  return 0;
}
