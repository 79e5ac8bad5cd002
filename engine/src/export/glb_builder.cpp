#include "glb_builder.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include "polymorph/core/error.h"

namespace polymorph::exporter::detail {
namespace {
void put_u32(std::string& s, std::uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);  // GLB is little-endian, as is every machine we build for
  s.append(b, 4);
}
const char* type_name(int comps) {
  switch (comps) {
    case 1: return "SCALAR";
    case 2: return "VEC2";
    case 3: return "VEC3";
    case 4: return "VEC4";
  }
  return "SCALAR";
}
}  // namespace

GlbBuilder::GlbBuilder() {
  doc_["asset"] = {{"version", "2.0"}, {"generator", "polymorph"}};
  doc_["bufferViews"] = nlohmann::json::array();
  doc_["accessors"] = nlohmann::json::array();
}

int GlbBuilder::push_view(const void* data, size_t bytes, int target) {
  while (bin_.size() % 4) bin_.push_back('\0');
  nlohmann::json view = {{"buffer", 0}, {"byteOffset", bin_.size()}, {"byteLength", bytes}};
  if (target) view["target"] = target;
  bin_.append(static_cast<const char*>(data), bytes);
  doc_["bufferViews"].push_back(view);
  return static_cast<int>(doc_["bufferViews"].size() - 1);
}

int GlbBuilder::add_floats(const std::vector<float>& data, int comps, bool vertex_attribute, bool min_max) {
  POLYMORPH_CHECK(comps >= 1 && comps <= 4 && data.size() % static_cast<size_t>(comps) == 0, "float accessor shape");
  const size_t count = data.size() / static_cast<size_t>(comps);
  if (count == 0) throw Error(ErrorCode::kExportFailed, "glTF export: empty accessor");
  const int view = push_view(data.data(), data.size() * sizeof(float), vertex_attribute ? 34962 : 0);
  nlohmann::json acc = {{"bufferView", view}, {"componentType", 5126}, {"count", count}, {"type", type_name(comps)}};
  if (min_max) {
    std::vector<float> lo(static_cast<size_t>(comps), std::numeric_limits<float>::infinity());
    std::vector<float> hi(static_cast<size_t>(comps), -std::numeric_limits<float>::infinity());
    for (size_t i = 0; i < count; ++i)
      for (size_t c = 0; c < static_cast<size_t>(comps); ++c) {
        const float v = data[i * static_cast<size_t>(comps) + c];
        lo[c] = std::min(lo[c], v);
        hi[c] = std::max(hi[c], v);
      }
    acc["min"] = lo;
    acc["max"] = hi;
  }
  doc_["accessors"].push_back(acc);
  return static_cast<int>(doc_["accessors"].size() - 1);
}

int GlbBuilder::add_indices(const std::vector<std::uint32_t>& idx) {
  if (idx.empty()) throw Error(ErrorCode::kExportFailed, "glTF export: no triangles");
  const int view = push_view(idx.data(), idx.size() * sizeof(std::uint32_t), 34963);
  doc_["accessors"].push_back({{"bufferView", view}, {"componentType", 5125}, {"count", idx.size()}, {"type", "SCALAR"}});
  return static_cast<int>(doc_["accessors"].size() - 1);
}

int GlbBuilder::add_view(const std::string& bytes) { return push_view(bytes.data(), bytes.size(), 0); }

std::string GlbBuilder::finish() {
  while (bin_.size() % 4) bin_.push_back('\0');
  doc_["buffers"] = nlohmann::json::array({{{"byteLength", bin_.size()}}});
  std::string json = doc_.dump();
  while (json.size() % 4) json.push_back(' ');
  const size_t total = 12 + 8 + json.size() + 8 + bin_.size();
  if (total > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorCode::kExportFailed, "glTF export: " + std::to_string(total) + " bytes exceed the 4 GiB GLB limit");
  std::string out;
  out.reserve(total);
  put_u32(out, 0x46546C67u);  // "glTF"
  put_u32(out, 2);
  put_u32(out, static_cast<std::uint32_t>(total));
  put_u32(out, static_cast<std::uint32_t>(json.size()));
  put_u32(out, 0x4E4F534Au);  // "JSON"
  out += json;
  put_u32(out, static_cast<std::uint32_t>(bin_.size()));
  put_u32(out, 0x004E4942u);  // "BIN\0"
  out += bin_;
  return out;
}

}  // namespace polymorph::exporter::detail
