#include "glb_builder.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include "polymorph/core/error.h"
#include "polymorph/core/memory.h"
#include "polymorph/core/parallel.h"

namespace polymorph::exporter::detail {
namespace {

constexpr size_t kChunkRows = 16384;

void put_u32(char* dst, std::uint32_t v) {
  std::memcpy(dst, &v, 4);  // GLB is little-endian, as is every machine we build for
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
size_t align4(size_t x) { return (x + 3) & ~size_t{3}; }

}  // namespace

GlbBuilder::GlbBuilder() {
  doc_["asset"] = {{"version", "2.0"}, {"generator", "polymorph"}};
  doc_["bufferViews"] = nlohmann::json::array();
  doc_["accessors"] = nlohmann::json::array();
}

void GlbBuilder::View::write(size_t begin, size_t end, char* dst, std::vector<float>& scratch) const {
  if (floats) {
    const size_t comps = row_bytes / sizeof(float);
    scratch.resize((end - begin) * comps);
    floats(begin, end, scratch.data());
    std::memcpy(dst, scratch.data(), scratch.size() * sizeof(float));
  } else if (faces) {
    for (size_t f = begin; f < end; ++f) {
      const auto& t = (*faces)[f];
      const std::uint32_t idx[3] = {static_cast<std::uint32_t>(t[0]), static_cast<std::uint32_t>(t[1]),
                                    static_cast<std::uint32_t>(t[2])};
      std::memcpy(dst + (f - begin) * sizeof idx, idx, sizeof idx);
    }
  } else {
    std::memcpy(dst, bytes.data() + begin, end - begin);
  }
}

int GlbBuilder::push_view(View v) {
  // byteOffset is set in finish(), when every view's size is known.
  nlohmann::json view = {{"buffer", 0}, {"byteOffset", 0}, {"byteLength", v.size()}};
  if (v.target) view["target"] = v.target;
  doc_["bufferViews"].push_back(view);
  views_.push_back(std::move(v));
  return static_cast<int>(views_.size() - 1);
}

int GlbBuilder::add_floats(size_t count, int comps, bool vertex_attribute, bool min_max, FloatRows rows) {
  POLYMORPH_CHECK(comps >= 1 && comps <= 4 && rows, "float accessor shape");
  if (count == 0) throw Error(ErrorCode::kExportFailed, "glTF export: empty accessor");
  View v;
  v.rows = count;
  v.row_bytes = static_cast<size_t>(comps) * sizeof(float);
  v.target = vertex_attribute ? 34962 : 0;
  v.floats = std::move(rows);
  nlohmann::json acc = {{"componentType", 5126}, {"count", count}, {"type", type_name(comps)}};
  if (min_max) {
    const auto c_n = static_cast<size_t>(comps);
    std::vector<float> lo(c_n, std::numeric_limits<float>::infinity());
    std::vector<float> hi(c_n, -std::numeric_limits<float>::infinity());
    std::vector<float> chunk;
    for (size_t b = 0; b < count; b += kChunkRows) {
      const size_t e = std::min(count, b + kChunkRows);
      chunk.resize((e - b) * c_n);
      v.floats(b, e, chunk.data());
      for (size_t i = 0; i < e - b; ++i)
        for (size_t c = 0; c < c_n; ++c) {
          const float x = chunk[i * c_n + c];
          lo[c] = std::min(lo[c], x);
          hi[c] = std::max(hi[c], x);
        }
    }
    acc["min"] = lo;
    acc["max"] = hi;
  }
  acc["bufferView"] = push_view(std::move(v));
  doc_["accessors"].push_back(acc);
  return static_cast<int>(doc_["accessors"].size() - 1);
}

int GlbBuilder::add_floats(const std::vector<float>& data, int comps, bool vertex_attribute, bool min_max) {
  POLYMORPH_CHECK(comps >= 1 && comps <= 4 && data.size() % static_cast<size_t>(comps) == 0, "float accessor shape");
  const auto c_n = static_cast<size_t>(comps);
  return add_floats(data.size() / c_n, comps, vertex_attribute, min_max,
                    [copy = data, c_n](size_t b, size_t e, float* dst) {
                      std::copy(copy.begin() + static_cast<std::ptrdiff_t>(b * c_n),
                                copy.begin() + static_cast<std::ptrdiff_t>(e * c_n), dst);
                    });
}

int GlbBuilder::add_indices(const std::vector<std::array<int, 3>>& faces) {
  if (faces.empty()) throw Error(ErrorCode::kExportFailed, "glTF export: no triangles");
  View v;
  v.rows = faces.size();
  v.row_bytes = 3 * sizeof(std::uint32_t);
  v.target = 34963;
  v.faces = &faces;
  const size_t count = faces.size() * 3;
  const int view = push_view(std::move(v));
  doc_["accessors"].push_back({{"bufferView", view}, {"componentType", 5125}, {"count", count}, {"type", "SCALAR"}});
  return static_cast<int>(doc_["accessors"].size() - 1);
}

int GlbBuilder::add_view(const std::string& bytes) {
  View v;
  v.rows = bytes.size();
  v.row_bytes = 1;
  v.bytes = bytes;
  return push_view(std::move(v));
}

std::string GlbBuilder::finish(int threads) {
  // Layout: each view 4-byte aligned, zero padding between.
  size_t off = 0;
  for (size_t i = 0; i < views_.size(); ++i) {
    off = align4(off);
    views_[i].offset = off;
    doc_["bufferViews"][i]["byteOffset"] = off;
    off += views_[i].size();
  }
  const size_t bin_size = align4(off);
  doc_["buffers"] = nlohmann::json::array({{{"byteLength", bin_size}}});
  std::string json = doc_.dump();
  while (json.size() % 4) json.push_back(' ');
  const size_t total = 12 + 8 + json.size() + 8 + bin_size;
  if (total > std::numeric_limits<std::uint32_t>::max())
    throw Error(ErrorCode::kExportFailed, "glTF export: " + std::to_string(total) + " bytes exceed the 4 GiB GLB limit");
  std::string out;
  out.reserve(total);
  advise_huge_pages(out.data(), total);
  out.resize(total);  // zeros: the padding
  char* p = out.data();
  put_u32(p, 0x46546C67u);  // "glTF"
  put_u32(p + 4, 2);
  put_u32(p + 8, static_cast<std::uint32_t>(total));
  put_u32(p + 12, static_cast<std::uint32_t>(json.size()));
  put_u32(p + 16, 0x4E4F534Au);  // "JSON"
  std::memcpy(p + 20, json.data(), json.size());
  char* bin_hdr = p + 20 + json.size();
  put_u32(bin_hdr, static_cast<std::uint32_t>(bin_size));
  put_u32(bin_hdr + 4, 0x004E4942u);  // "BIN\0"
  char* bin = bin_hdr + 8;

  // Chunks of rows of every view, written on up to `threads` threads.
  struct Chunk {
    size_t view, begin, end;
  };
  std::vector<Chunk> chunks;
  for (size_t i = 0; i < views_.size(); ++i) {
    const size_t step = views_[i].row_bytes == 1 ? kChunkRows * 16 : kChunkRows;
    for (size_t b = 0; b < views_[i].rows; b += step) chunks.push_back({i, b, std::min(views_[i].rows, b + step)});
  }
  // Threads only pay off for big buffers (a thread start costs about as much as 100 kB).
  const int n_threads = bin_size >= (size_t{4} << 20) ? threads : 1;
  // Each worker has its own scratch buffer for the float rows.
  parallel::for_each_index_with<std::vector<float>>(chunks.size(), n_threads, [&](size_t c, std::vector<float>& scratch) {
    const Chunk& ch = chunks[c];
    const View& v = views_[ch.view];
    v.write(ch.begin, ch.end, bin + v.offset + ch.begin * v.row_bytes, scratch);
  });
  return out;
}

}  // namespace polymorph::exporter::detail
