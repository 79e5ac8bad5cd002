#include "polymorph/io/gltf.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include <draco/compression/decode.h>
#include <draco/core/decoder_buffer.h>
#include <nlohmann/json.hpp>

#include "tinygltf_config.h"

namespace polymorph::io {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;
constexpr uint32_t kChunkBin = 0x004E4942;

[[noreturn]] void fail(ErrorCode code, const std::string& msg, json details = json::object()) {
  throw Error(code, msg, std::move(details));
}

uint32_t read_u32le(const char* p) {
  const auto* u = reinterpret_cast<const unsigned char*>(p);
  return static_cast<uint32_t>(u[0]) | static_cast<uint32_t>(u[1]) << 8 | static_cast<uint32_t>(u[2]) << 16 |
         static_cast<uint32_t>(u[3]) << 24;
}
void put_u32le(std::string& s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}

// ---------------------------------------------------------------------------------------------
// GLB container: checked here completely, so tinygltf only ever sees a well-formed container.

struct GlbParts {
  std::string_view json;
  std::string_view bin;
  bool has_bin = false;
};

GlbParts split_glb(std::string_view b) {
  if (b.size() < 12)
    fail(ErrorCode::kParseError,
         "GLB is truncated: " + std::to_string(b.size()) + " bytes, the header alone needs 12");
  if (read_u32le(b.data()) != kGlbMagic) fail(ErrorCode::kParseError, "not a GLB file (the first 4 bytes are not 'glTF')");
  const uint32_t version = read_u32le(b.data() + 4);
  if (version != 2)
    fail(ErrorCode::kUnsupportedFormat, "GLB version " + std::to_string(version) + " (only glTF 2.0 is supported)");
  const uint32_t length = read_u32le(b.data() + 8);
  if (length > b.size())
    fail(ErrorCode::kParseError, "GLB is truncated: the header declares " + std::to_string(length) +
                                     " bytes but there are " + std::to_string(b.size()),
         {{"declared", length}, {"actual", b.size()}});
  if (length < 20) fail(ErrorCode::kParseError, "GLB header declares " + std::to_string(length) + " bytes: too short for a JSON chunk");
  GlbParts parts;
  size_t off = 12;
  int chunk = 0;
  bool has_json = false;
  while (off < length) {
    if (length - off < 8)
      fail(ErrorCode::kParseError, "GLB chunk " + std::to_string(chunk) + " header at byte " + std::to_string(off) +
                                       " is cut off by the declared length " + std::to_string(length));
    const uint32_t clen = read_u32le(b.data() + off);
    const uint32_t ctype = read_u32le(b.data() + off + 4);
    if (static_cast<uint64_t>(off) + 8 + clen > length)
      fail(ErrorCode::kParseError,
           "GLB chunk " + std::to_string(chunk) + " declares " + std::to_string(clen) + " bytes at byte " +
               std::to_string(off + 8) + " but the file ends at byte " + std::to_string(length),
           {{"chunk", chunk}, {"chunk_length", clen}});
    std::string_view data = b.substr(off + 8, clen);
    if (chunk == 0) {
      if (ctype != kChunkJson) fail(ErrorCode::kParseError, "GLB chunk 0 is not the JSON chunk");
      parts.json = data;
      has_json = true;
    } else if (ctype == kChunkBin) {
      if (chunk != 1) fail(ErrorCode::kParseError, "GLB BIN chunk must directly follow the JSON chunk");
      if (clen % 4 != 0)
        fail(ErrorCode::kParseError, "GLB BIN chunk length " + std::to_string(clen) + " is not a multiple of 4");
      parts.bin = data;
      parts.has_bin = true;
    } else if (ctype == kChunkJson) {
      fail(ErrorCode::kParseError, "GLB has a second JSON chunk (chunk " + std::to_string(chunk) + ")");
    }  // other chunk types are skipped, as the spec asks
    off += 8 + static_cast<size_t>(clen);
    ++chunk;
  }
  if (!has_json || parts.json.empty()) fail(ErrorCode::kParseError, "GLB has an empty JSON chunk");
  return parts;
}

// A canonical GLB (header, JSON chunk, optional BIN chunk) for tinygltf.
std::string canonical_glb(const GlbParts& p) {
  std::string json(p.json);
  while (json.size() % 4) json.push_back(' ');
  std::string out;
  const size_t total = 12 + 8 + json.size() + (p.has_bin ? 8 + p.bin.size() : 0);
  if (total > std::numeric_limits<uint32_t>::max()) fail(ErrorCode::kLimitExceeded, "GLB larger than 4 GiB");
  out.reserve(total);
  put_u32le(out, kGlbMagic);
  put_u32le(out, 2);
  put_u32le(out, static_cast<uint32_t>(total));
  put_u32le(out, static_cast<uint32_t>(json.size()));
  put_u32le(out, kChunkJson);
  out += json;
  if (p.has_bin) {
    put_u32le(out, static_cast<uint32_t>(p.bin.size()));
    put_u32le(out, kChunkBin);
    out.append(p.bin.data(), p.bin.size());
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// URI policy.

std::string percent_decode(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '%' && i + 2 < s.size() && std::isxdigit(static_cast<unsigned char>(s[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(s[i + 2]))) {
      out.push_back(static_cast<char>(std::stoi(s.substr(i + 1, 2), nullptr, 16)));
      i += 2;
    } else {
      out.push_back(s[i]);
    }
  }
  return out;
}

bool has_scheme(const std::string& uri) {
  // RFC 3986: scheme = ALPHA *( ALPHA / DIGIT / "+" / "-" / "." ) ":"
  if (uri.empty() || !std::isalpha(static_cast<unsigned char>(uri[0]))) return false;
  for (size_t i = 1; i < uri.size(); ++i) {
    const char c = uri[i];
    if (c == ':') return true;
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '+' && c != '-' && c != '.') return false;
  }
  return false;
}

// Why a relative URI is refused when loading from a path, or empty when it is fine.
std::string relative_uri_problem(const std::string& raw) {
  const std::string uri = percent_decode(raw);
  if (uri.empty()) return "it is empty";
  if (has_scheme(uri)) return "it has a scheme";
  if (uri[0] == '/' || uri[0] == '\\') return "it is an absolute path";
  if (uri.find('\\') != std::string::npos) return "it contains a backslash";
  if (uri.find('\0') != std::string::npos) return "it contains a NUL byte";
  size_t start = 0;
  while (start <= uri.size()) {
    size_t end = uri.find('/', start);
    if (end == std::string::npos) end = uri.size();
    if (uri.compare(start, end - start, "..") == 0) return "it leaves the file's folder ('..')";
    start = end + 1;
  }
  return {};
}

std::string shorten(const std::string& uri) { return uri.size() > 80 ? uri.substr(0, 77) + "..." : uri; }

// Applies the URI policy to buffers[] and images[] of the glTF JSON; checks that relative buffer
// files exist (kIoError naming them).
void check_uris(const json& doc, const GltfReadOptions& opt) {
  for (const char* kind : {"buffers", "images"}) {
    auto it = doc.find(kind);
    if (it == doc.end() || !it->is_array()) continue;
    const std::string what = std::string(kind) == "buffers" ? "buffer" : "image";
    for (size_t i = 0; i < it->size(); ++i) {
      const json& item = (*it)[i];
      if (!item.is_object()) continue;
      auto u = item.find("uri");
      if (u == item.end() || !u->is_string()) continue;
      const std::string uri = u->get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;
      const json details = {{"uri", shorten(uri)}, {what, i}};
      if (opt.base_dir.empty())
        fail(ErrorCode::kExternalUri,
             what + " " + std::to_string(i) + " refers to the external URI '" + shorten(uri) +
                 "'; a mesh loaded from memory may only use embedded (data:) URIs",
             details);
      const std::string why = relative_uri_problem(uri);
      if (!why.empty())
        fail(ErrorCode::kExternalUri,
             what + " " + std::to_string(i) + " URI '" + shorten(uri) + "' is refused: " + why +
                 " (only relative paths inside the file's folder are allowed)",
             details);
      if (what == "buffer") {
        const fs::path p = fs::path(opt.base_dir) / percent_decode(uri);
        std::error_code ec;
        if (!fs::is_regular_file(p, ec))
          fail(ErrorCode::kIoError, "buffer " + std::to_string(i) + " file '" + uri + "' not found in '" + opt.base_dir + "'",
               details);
      }
    }
  }
}

// File callbacks for tinygltf: only files inside the allowed folder can be seen or read.
struct FsPolicy {
  std::string base_dir;  // empty: nothing may be read
};

bool inside_base(const std::string& path, const FsPolicy& pol) {
  if (pol.base_dir.empty()) return false;
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(fs::path(pol.base_dir), ec);
  if (ec) return false;
  const fs::path p = fs::weakly_canonical(fs::path(path), ec);
  if (ec) return false;
  auto [bi, pi] = std::mismatch(base.begin(), base.end(), p.begin(), p.end());
  return bi == base.end() && pi != p.end();
}

bool fs_exists(const std::string& path, void* user) {
  const auto& pol = *static_cast<const FsPolicy*>(user);
  std::error_code ec;
  return inside_base(path, pol) && fs::is_regular_file(path, ec);
}
std::string fs_expand(const std::string& path, void*) { return path; }
bool fs_read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  const auto& pol = *static_cast<const FsPolicy*>(user);
  if (!inside_base(path, pol)) {
    if (err) *err += "refused to read '" + path + "'";
    return false;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (err) *err += "cannot open '" + path + "'";
    return false;
  }
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return true;
}
bool fs_write(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  if (err) *err += "writing is disabled";
  return false;
}

// Keeps only the image's name/URI: textures are never decoded here.
bool keep_image_name(tinygltf::Image*, const int, std::string*, std::string*, int, int, const unsigned char*, int,
                     void*) {
  return true;
}

// ---------------------------------------------------------------------------------------------
// Accessor reading with bounds checks.

using Mat4 = Eigen::Matrix4d;

int component_count(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT2: return 4;
    case TINYGLTF_TYPE_MAT3: return 9;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}
int component_size(int ct) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    case TINYGLTF_COMPONENT_TYPE_DOUBLE: return 8;
    default: return 0;
  }
}

double read_component(const unsigned char* p, int ct, bool normalized) {
  switch (ct) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_DOUBLE: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    default: return 0;
  }
}

// All elements of an accessor as doubles (count * components), checked against its buffer view.
std::vector<double> read_accessor(const tinygltf::Model& m, int index, const std::string& what, int* ncomp_out) {
  if (index < 0 || static_cast<size_t>(index) >= m.accessors.size())
    fail(ErrorCode::kIndexOutOfRange,
         what + " refers to accessor " + std::to_string(index) + " but there are " + std::to_string(m.accessors.size()),
         {{"accessor", index}});
  const tinygltf::Accessor& a = m.accessors[static_cast<size_t>(index)];
  const std::string name = "accessor " + std::to_string(index) + " (" + what + ")";
  const int nc = component_count(a.type);
  const int cs = component_size(a.componentType);
  if (nc == 0 || cs == 0) fail(ErrorCode::kParseError, name + " has an unknown type or component type");
  if (a.sparse.isSparse) fail(ErrorCode::kUnsupportedFormat, name + " is sparse; sparse accessors are not supported");
  *ncomp_out = nc;
  const size_t count = a.count;
  const size_t elem = static_cast<size_t>(nc) * static_cast<size_t>(cs);
  if (count > (size_t{1} << 31) / std::max<size_t>(1, static_cast<size_t>(nc)))
    fail(ErrorCode::kLimitExceeded, name + " has too many elements (" + std::to_string(count) + ")");
  std::vector<double> out(count * static_cast<size_t>(nc), 0.0);
  if (a.bufferView < 0) return out;  // all zeros, as the spec says for an accessor without a view
  if (static_cast<size_t>(a.bufferView) >= m.bufferViews.size())
    fail(ErrorCode::kIndexOutOfRange, name + " refers to bufferView " + std::to_string(a.bufferView) +
                                          " but there are " + std::to_string(m.bufferViews.size()),
         {{"accessor", index}});
  const tinygltf::BufferView& bv = m.bufferViews[static_cast<size_t>(a.bufferView)];
  if (bv.buffer < 0 || static_cast<size_t>(bv.buffer) >= m.buffers.size())
    fail(ErrorCode::kIndexOutOfRange, "bufferView " + std::to_string(a.bufferView) + " refers to buffer " +
                                          std::to_string(bv.buffer) + " which does not exist",
         {{"bufferView", a.bufferView}});
  const tinygltf::Buffer& buf = m.buffers[static_cast<size_t>(bv.buffer)];
  if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset)
    fail(ErrorCode::kIndexOutOfRange,
         "bufferView " + std::to_string(a.bufferView) + " spans bytes " + std::to_string(bv.byteOffset) + ".." +
             std::to_string(bv.byteOffset + bv.byteLength) + " but buffer " + std::to_string(bv.buffer) + " has " +
             std::to_string(buf.data.size()),
         {{"bufferView", a.bufferView}});
  const size_t stride = bv.byteStride > 0 ? bv.byteStride : elem;
  if (stride < elem) fail(ErrorCode::kParseError, name + ": byteStride " + std::to_string(stride) + " is smaller than an element");
  if (count > 0) {
    const uint64_t need = static_cast<uint64_t>(a.byteOffset) + static_cast<uint64_t>(stride) * (count - 1) + elem;
    if (need > bv.byteLength)
      fail(ErrorCode::kIndexOutOfRange,
           name + " reads " + std::to_string(count) + " elements up to byte " + std::to_string(need) +
               " of bufferView " + std::to_string(a.bufferView) + " which has " + std::to_string(bv.byteLength),
           {{"accessor", index}, {"needed", need}, {"available", bv.byteLength}});
  }
  const unsigned char* base = buf.data.data() + bv.byteOffset + a.byteOffset;
  for (size_t i = 0; i < count; ++i)
    for (int c = 0; c < nc; ++c)
      out[i * static_cast<size_t>(nc) + static_cast<size_t>(c)] =
          read_component(base + i * stride + static_cast<size_t>(c * cs), a.componentType, a.normalized);
  return out;
}

// One primitive's raw vertex data, before transforms.
struct PrimData {
  std::vector<Vec3> pos;
  std::vector<Vec3> nrm;
  std::vector<Vec2> uv;
  std::vector<Vec4> col;
  std::vector<uint32_t> idx;
  bool has_idx = false;
};

void to_attr(const std::vector<double>& v, int nc, const std::string& what, PrimData& d, const std::string& attr) {
  const size_t n = nc > 0 ? v.size() / static_cast<size_t>(nc) : 0;
  auto need = [&](int k) {
    if (nc != k) fail(ErrorCode::kParseError, what + " has " + std::to_string(nc) + " components, expected " + std::to_string(k));
  };
  if (attr == "POSITION") {
    need(3);
    d.pos.resize(n);
    for (size_t i = 0; i < n; ++i) d.pos[i] = Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  } else if (attr == "NORMAL") {
    need(3);
    d.nrm.resize(n);
    for (size_t i = 0; i < n; ++i) d.nrm[i] = Vec3(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  } else if (attr == "TEXCOORD_0") {
    need(2);
    d.uv.resize(n);
    for (size_t i = 0; i < n; ++i) d.uv[i] = Vec2(v[2 * i], v[2 * i + 1]);
  } else if (attr == "COLOR_0") {
    if (nc != 3 && nc != 4) need(4);
    d.col.resize(n);
    const size_t s = static_cast<size_t>(nc);
    for (size_t i = 0; i < n; ++i) d.col[i] = Vec4(v[s * i], v[s * i + 1], v[s * i + 2], nc == 4 ? v[s * i + 3] : 1.0);
  }
}

// Decodes a KHR_draco_mesh_compression primitive with every reference checked.
PrimData decode_draco(const tinygltf::Model& m, const tinygltf::Value& ext, const std::string& what) {
  PrimData d;
  const tinygltf::Value& bvv = ext.Get("bufferView");
  const tinygltf::Value& attrs = ext.Get("attributes");
  if (!bvv.IsNumber() || !attrs.IsObject())
    fail(ErrorCode::kParseError, what + ": KHR_draco_mesh_compression needs 'bufferView' and 'attributes'");
  const int bvi = bvv.GetNumberAsInt();
  if (bvi < 0 || static_cast<size_t>(bvi) >= m.bufferViews.size())
    fail(ErrorCode::kIndexOutOfRange, what + ": Draco bufferView " + std::to_string(bvi) + " does not exist");
  const tinygltf::BufferView& bv = m.bufferViews[static_cast<size_t>(bvi)];
  if (bv.buffer < 0 || static_cast<size_t>(bv.buffer) >= m.buffers.size())
    fail(ErrorCode::kIndexOutOfRange, what + ": Draco bufferView " + std::to_string(bvi) + " refers to a missing buffer");
  const tinygltf::Buffer& buf = m.buffers[static_cast<size_t>(bv.buffer)];
  if (bv.byteOffset > buf.data.size() || bv.byteLength > buf.data.size() - bv.byteOffset)
    fail(ErrorCode::kIndexOutOfRange, what + ": Draco bufferView " + std::to_string(bvi) + " runs past its buffer");
  draco::DecoderBuffer db;
  db.Init(reinterpret_cast<const char*>(buf.data.data() + bv.byteOffset), bv.byteLength);
  draco::Decoder decoder;
  auto res = decoder.DecodeMeshFromBuffer(&db);
  if (!res.ok()) fail(ErrorCode::kParseError, what + ": Draco data does not decode: " + res.status().error_msg_string());
  const std::unique_ptr<draco::Mesh> mesh = std::move(res).value();
  const size_t np = mesh->num_points();
  d.has_idx = true;
  d.idx.reserve(static_cast<size_t>(mesh->num_faces()) * 3);
  for (draco::FaceIndex f(0); f < mesh->num_faces(); ++f)
    for (int k = 0; k < 3; ++k) d.idx.push_back(mesh->face(f)[k].value());
  for (const std::string attr : {"POSITION", "NORMAL", "TEXCOORD_0", "COLOR_0"}) {
    const tinygltf::Value& id = attrs.Get(attr);
    if (!id.IsNumber()) {
      if (attr == "POSITION") fail(ErrorCode::kParseError, what + ": Draco primitive has no POSITION");
      continue;
    }
    const draco::PointAttribute* pa = mesh->GetAttributeByUniqueId(static_cast<uint32_t>(id.GetNumberAsInt()));
    if (!pa) fail(ErrorCode::kParseError, what + ": Draco attribute id " + std::to_string(id.GetNumberAsInt()) + " for " + attr + " is missing");
    const int nc = pa->num_components();
    if (nc < 1 || nc > 4) fail(ErrorCode::kParseError, what + ": Draco attribute " + attr + " has " + std::to_string(nc) + " components");
    // ConvertValue scales integer attributes that Draco marks as normalized to [0, 1] / [-1, 1].
    std::vector<double> v(np * static_cast<size_t>(nc));
    float tmp[4] = {0, 0, 0, 0};
    for (draco::PointIndex p(0); p < static_cast<uint32_t>(np); ++p) {
      if (!pa->ConvertValue<float>(pa->mapped_index(p), static_cast<int8_t>(nc), tmp))
        fail(ErrorCode::kParseError, what + ": Draco attribute " + attr + " cannot be read");
      for (int c = 0; c < nc; ++c) v[p.value() * static_cast<size_t>(nc) + static_cast<size_t>(c)] = tmp[c];
    }
    to_attr(v, nc, what + " Draco " + attr, d, attr);
  }
  return d;
}

PrimData read_primitive(const tinygltf::Model& m, const tinygltf::Primitive& prim, const std::string& what) {
  auto ext = prim.extensions.find("KHR_draco_mesh_compression");
  if (ext != prim.extensions.end()) return decode_draco(m, ext->second, what);
  PrimData d;
  auto pos = prim.attributes.find("POSITION");
  if (pos == prim.attributes.end()) fail(ErrorCode::kParseError, what + " has no POSITION attribute");
  for (const std::string attr : {"POSITION", "NORMAL", "TEXCOORD_0", "COLOR_0"}) {
    auto it = prim.attributes.find(attr);
    if (it == prim.attributes.end()) continue;
    int nc = 0;
    const std::string w = what + " " + attr;
    std::vector<double> v = read_accessor(m, it->second, w, &nc);
    to_attr(v, nc, w, d, attr);
  }
  if (prim.indices >= 0) {
    int nc = 0;
    const std::string w = what + " indices";
    const auto& acc = m.accessors.at(static_cast<size_t>(std::max(0, prim.indices)));
    std::vector<double> v = read_accessor(m, prim.indices, w, &nc);
    if (nc != 1) fail(ErrorCode::kParseError, w + " are not SCALAR");
    if (acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
        acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        acc.componentType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
      fail(ErrorCode::kParseError, w + " must be unsigned byte, short or int");
    d.has_idx = true;
    d.idx.reserve(v.size());
    for (double x : v) d.idx.push_back(static_cast<uint32_t>(x));
  }
  return d;
}

Mat4 local_matrix(const tinygltf::Node& n, const std::string& what) {
  Mat4 M = Mat4::Identity();
  if (n.matrix.size() == 16) {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) M(r, c) = n.matrix[static_cast<size_t>(4 * c + r)];
    return M;
  }
  if (!n.matrix.empty()) fail(ErrorCode::kParseError, what + " matrix needs 16 numbers");
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  if (n.translation.size() == 3) T.translate(Vec3(n.translation[0], n.translation[1], n.translation[2]));
  if (n.rotation.size() == 4) {
    Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
    if (q.norm() > 0) T.rotate(q.normalized());
  }
  if (n.scale.size() == 3) T.scale(Vec3(n.scale[0], n.scale[1], n.scale[2]));
  return T.matrix();
}

struct Collector {
  const tinygltf::Model& m;
  MeshData out;
  bool any_nrm = false, any_uv = false, any_col = false;
  size_t budget_faces = size_t{1} << 28;

  void add_mesh(int mesh_index, const Mat4& M) {
    const tinygltf::Mesh& mesh = m.meshes[static_cast<size_t>(mesh_index)];
    const std::string mname = "mesh " + std::to_string(mesh_index) + (mesh.name.empty() ? "" : " '" + mesh.name + "'");
    const Eigen::Matrix3d L = M.topLeftCorner<3, 3>();
    const bool flip = L.determinant() < 0;
    Eigen::Matrix3d N = L;
    if (std::abs(L.determinant()) > 0) N = L.inverse().transpose();
    for (size_t p = 0; p < mesh.primitives.size(); ++p) {
      const tinygltf::Primitive& prim = mesh.primitives[p];
      const std::string what = mname + " primitive " + std::to_string(p);
      const char* mode_name = nullptr;
      switch (prim.mode) {
        case TINYGLTF_MODE_POINTS: mode_name = "POINTS"; break;
        case TINYGLTF_MODE_LINE: mode_name = "LINES"; break;
        case TINYGLTF_MODE_LINE_LOOP: mode_name = "LINE_LOOP"; break;
        case TINYGLTF_MODE_LINE_STRIP: mode_name = "LINE_STRIP"; break;
        case TINYGLTF_MODE_TRIANGLES:
        case TINYGLTF_MODE_TRIANGLE_STRIP:
        case TINYGLTF_MODE_TRIANGLE_FAN: break;
        default: fail(ErrorCode::kParseError, what + " has unknown mode " + std::to_string(prim.mode));
      }
      if (mode_name)
        fail(ErrorCode::kUnsupportedPrimitive,
             what + " is drawn as " + mode_name + "; only triangle primitives can be morphed",
             {{"mesh", mesh_index}, {"primitive", p}, {"mode", mode_name}});
      PrimData d = read_primitive(m, prim, what);
      const size_t nv = d.pos.size();
      auto check_len = [&](size_t n, const char* attr) {
        if (n != 0 && n != nv)
          fail(ErrorCode::kParseError, what + " " + attr + " has " + std::to_string(n) + " elements but POSITION has " + std::to_string(nv));
      };
      check_len(d.nrm.size(), "NORMAL");
      check_len(d.uv.size(), "TEXCOORD_0");
      check_len(d.col.size(), "COLOR_0");
      std::vector<uint32_t> seq;
      if (!d.has_idx) {
        seq.resize(nv);
        for (size_t i = 0; i < nv; ++i) seq[i] = static_cast<uint32_t>(i);
      }
      const std::vector<uint32_t>& ids = d.has_idx ? d.idx : seq;
      for (size_t i = 0; i < ids.size(); ++i)
        if (ids[i] >= nv)
          fail(ErrorCode::kIndexOutOfRange,
               what + " index " + std::to_string(i) + " is " + std::to_string(ids[i]) + " but there are " +
                   std::to_string(nv) + " vertices",
               {{"mesh", mesh_index}, {"primitive", p}, {"index", i}});
      std::vector<std::array<uint32_t, 3>> tris;
      if (prim.mode == TINYGLTF_MODE_TRIANGLES) {
        if (ids.size() % 3 != 0)
          fail(ErrorCode::kParseError, what + " has " + std::to_string(ids.size()) + " indices, not a multiple of 3");
        for (size_t i = 0; i + 2 < ids.size(); i += 3) tris.push_back({ids[i], ids[i + 1], ids[i + 2]});
      } else if (prim.mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        for (size_t i = 0; i + 2 < ids.size(); ++i) {
          std::array<uint32_t, 3> t = i % 2 == 0 ? std::array<uint32_t, 3>{ids[i], ids[i + 1], ids[i + 2]}
                                                 : std::array<uint32_t, 3>{ids[i + 1], ids[i], ids[i + 2]};
          if (t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) tris.push_back(t);  // strips use degenerate joins
        }
      } else {
        for (size_t i = 1; i + 1 < ids.size(); ++i) tris.push_back({ids[0], ids[i], ids[i + 1]});
      }
      if (out.triangles.size() + tris.size() > budget_faces) fail(ErrorCode::kLimitExceeded, "glTF has too many triangles");
      const size_t base = out.positions.size();
      for (const Vec3& q : d.pos) out.positions.push_back((M * q.homogeneous()).head<3>());
      any_nrm |= !d.nrm.empty();
      any_uv |= !d.uv.empty();
      any_col |= !d.col.empty();
      const size_t first_corner = out.triangles.size() * 3;
      for (auto t : tris) {
        if (flip) std::swap(t[1], t[2]);
        out.triangles.push_back({static_cast<int>(base + t[0]), static_cast<int>(base + t[1]), static_cast<int>(base + t[2])});
        for (uint32_t v : t) {
          out.corner_normals.push_back(d.nrm.empty() ? Vec3::Zero() : Vec3((N * d.nrm[v]).normalized()));
          out.corner_uvs.push_back(d.uv.empty() ? Vec2::Zero() : d.uv[v]);
          out.corner_colors.push_back(d.col.empty() ? Vec4::Ones() : d.col[v]);
        }
      }
      (void)first_corner;
      if (out.texture_name.empty() && prim.material >= 0 && static_cast<size_t>(prim.material) < m.materials.size()) {
        const int tex = m.materials[static_cast<size_t>(prim.material)].pbrMetallicRoughness.baseColorTexture.index;
        if (tex >= 0 && static_cast<size_t>(tex) < m.textures.size()) {
          const int src = m.textures[static_cast<size_t>(tex)].source;
          if (src >= 0 && static_cast<size_t>(src) < m.images.size()) {
            const tinygltf::Image& img = m.images[static_cast<size_t>(src)];
            if (!img.name.empty()) out.texture_name = img.name;
            else if (!img.uri.empty() && img.uri.rfind("data:", 0) != 0) out.texture_name = img.uri;
            else out.texture_name = "image " + std::to_string(src);
          }
        }
      }
    }
  }

  void visit(int node, const Mat4& parent, std::vector<char>& on_path, size_t depth) {
    if (node < 0 || static_cast<size_t>(node) >= m.nodes.size())
      fail(ErrorCode::kIndexOutOfRange, "node " + std::to_string(node) + " does not exist (there are " +
                                            std::to_string(m.nodes.size()) + " nodes)");
    if (on_path[static_cast<size_t>(node)] || depth > 1000)
      fail(ErrorCode::kParseError, "node " + std::to_string(node) + " is its own ancestor (the node tree has a cycle)");
    on_path[static_cast<size_t>(node)] = 1;
    const tinygltf::Node& n = m.nodes[static_cast<size_t>(node)];
    const Mat4 M = parent * local_matrix(n, "node " + std::to_string(node));
    if (n.mesh >= 0) {
      if (static_cast<size_t>(n.mesh) >= m.meshes.size())
        fail(ErrorCode::kIndexOutOfRange, "node " + std::to_string(node) + " refers to mesh " + std::to_string(n.mesh) +
                                              " which does not exist");
      add_mesh(n.mesh, M);
    }
    for (int c : n.children) visit(c, M, on_path, depth + 1);
    on_path[static_cast<size_t>(node)] = 0;
  }
};

}  // namespace

MeshData read_gltf(std::string_view bytes, const GltfReadOptions& opt) {
  std::string glb;  // canonical container handed to tinygltf
  std::string_view json_text = bytes;
  if (opt.binary) {
    json_text = split_glb(bytes).json;
  }
  json doc;
  try {
    doc = json::parse(json_text.begin(), json_text.end());
  } catch (const json::exception& e) {
    fail(ErrorCode::kParseError, std::string("glTF JSON is malformed: ") + e.what());
  }
  if (!doc.is_object()) fail(ErrorCode::kParseError, "glTF JSON is not an object");
  check_uris(doc, opt);
  // Draco primitives are decoded here (decode_draco); their "indices" accessor has no buffer view
  // until decoded, which tinygltf would refuse, so it is dropped before tinygltf parses the JSON.
  bool rewritten = false;
  if (auto meshes = doc.find("meshes"); meshes != doc.end() && meshes->is_array())
    for (json& mesh : *meshes) {
      if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
      for (json& prim : mesh["primitives"]) {
        if (!prim.is_object() || !prim.contains("extensions") || !prim["extensions"].is_object()) continue;
        if (prim["extensions"].contains("KHR_draco_mesh_compression") && prim.contains("indices")) {
          prim.erase("indices");
          rewritten = true;
        }
      }
    }
  std::string text;  // the JSON tinygltf parses
  if (rewritten) {
    text = doc.dump();
  } else {
    text.assign(json_text.data(), json_text.size());
  }
  if (opt.binary) {
    GlbParts parts = split_glb(bytes);
    parts.json = text;
    glb = canonical_glb(parts);
  }

  tinygltf::TinyGLTF loader;
  FsPolicy policy{opt.base_dir};
  tinygltf::FsCallbacks cbs{&fs_exists, &fs_expand, &fs_read, &fs_write, &policy};
  loader.SetFsCallbacks(cbs);
  loader.SetImageLoader(&keep_image_name, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  const std::string base = opt.base_dir.empty() ? std::string() : opt.base_dir;
  if (opt.binary) {
    ok = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(glb.data()),
                                     static_cast<unsigned int>(glb.size()), base);
  } else {
    if (bytes.size() > std::numeric_limits<unsigned int>::max()) fail(ErrorCode::kLimitExceeded, "glTF JSON larger than 4 GiB");
    ok = loader.LoadASCIIFromString(&model, &err, &warn, text.data(), static_cast<unsigned int>(text.size()), base);
  }
  if (!ok) {
    while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
    fail(ErrorCode::kParseError, "glTF is invalid: " + (err.empty() ? std::string("unknown reason") : err));
  }

  Collector col{model, {}};
  std::vector<char> on_path(model.nodes.size(), 0);
  if (!model.scenes.empty()) {
    int scene = model.defaultScene >= 0 ? model.defaultScene : 0;
    if (static_cast<size_t>(scene) >= model.scenes.size())
      fail(ErrorCode::kIndexOutOfRange, "default scene " + std::to_string(scene) + " does not exist");
    for (int n : model.scenes[static_cast<size_t>(scene)].nodes) col.visit(n, Mat4::Identity(), on_path, 0);
  } else {
    // No scene: every mesh once, untransformed.
    for (size_t i = 0; i < model.meshes.size(); ++i) col.add_mesh(static_cast<int>(i), Mat4::Identity());
  }
  MeshData out = std::move(col.out);
  if (out.triangles.empty()) fail(ErrorCode::kEmptyMesh, "the glTF has no triangles in its default scene");
  if (!col.any_nrm) out.corner_normals.clear();
  if (!col.any_uv) out.corner_uvs.clear();
  if (!col.any_col) out.corner_colors.clear();
  return out;
}

// ---------------------------------------------------------------------------------------------
// Writing.

std::string write_glb(const SurfaceMesh& mesh) {
  const size_t nv = mesh.n_vertices(), nf = mesh.n_faces();
  std::vector<Vec3> normals(nv, Vec3::Zero());
  for (size_t f = 0; f < nf; ++f) {
    auto v = mesh.vertices(Face(static_cast<int>(f)));
    const Vec3 n = (mesh.position(v[1]) - mesh.position(v[0])).cross(mesh.position(v[2]) - mesh.position(v[0]));
    for (auto x : v) normals[static_cast<size_t>(x.idx())] += n;  // area weighted
  }
  std::string bin;
  bin.reserve(nv * 24 + nf * 12);
  auto put_f = [&](double d) {
    const float f = static_cast<float>(d);
    char b[4];
    std::memcpy(b, &f, 4);
    bin.append(b, 4);
  };
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3& p : mesh.positions()) {
    for (int k = 0; k < 3; ++k) put_f(p[k]);
    lo = lo.cwiseMin(p.cast<float>().cast<double>());
    hi = hi.cwiseMax(p.cast<float>().cast<double>());
  }
  const size_t nrm_off = bin.size();
  for (Vec3 n : normals) {
    const double len = n.norm();
    n = len > 0 ? Vec3(n / len) : Vec3(0, 0, 1);
    for (int k = 0; k < 3; ++k) put_f(n[k]);
  }
  const size_t idx_off = bin.size();
  for (size_t f = 0; f < nf; ++f)
    for (auto v : mesh.vertices(Face(static_cast<int>(f)))) put_u32le(bin, static_cast<uint32_t>(v.idx()));
  const size_t idx_len = bin.size() - idx_off;
  while (bin.size() % 4) bin.push_back('\0');
  if (nv == 0) lo = hi = Vec3::Zero();

  json doc = {
      {"asset", {{"version", "2.0"}, {"generator", "polymorph"}}},
      {"scene", 0},
      {"scenes", json::array({{{"nodes", json::array({0})}}})},
      {"nodes", json::array({{{"mesh", 0}}})},
      {"meshes", json::array({{{"primitives", json::array({{{"attributes", {{"POSITION", 0}, {"NORMAL", 1}}},
                                                            {"indices", 2},
                                                            {"mode", 4}}})}}})},
      {"buffers", json::array({{{"byteLength", bin.size()}}})},
      {"bufferViews", json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", nrm_off}, {"target", 34962}},
                                   {{"buffer", 0}, {"byteOffset", nrm_off}, {"byteLength", idx_off - nrm_off}, {"target", 34962}},
                                   {{"buffer", 0}, {"byteOffset", idx_off}, {"byteLength", idx_len}, {"target", 34963}}})},
      {"accessors", json::array({{{"bufferView", 0}, {"componentType", 5126}, {"count", nv}, {"type", "VEC3"},
                                  {"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}},
                                 {{"bufferView", 1}, {"componentType", 5126}, {"count", nv}, {"type", "VEC3"}},
                                 {{"bufferView", 2}, {"componentType", 5125}, {"count", nf * 3}, {"type", "SCALAR"}}})},
  };
  if (nv == 0 || nf == 0) fail(ErrorCode::kExportFailed, "cannot write an empty mesh as glTF");
  GlbParts parts;
  const std::string text = doc.dump();
  parts.json = text;
  parts.bin = bin;
  parts.has_bin = true;
  return canonical_glb(parts);
}

void write_file(const std::string& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(ErrorCode::kIoError, "cannot write '" + path + "'", {{"path", path}});
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw Error(ErrorCode::kIoError, "writing '" + path + "' failed", {{"path", path}});
}

void write_glb_file(const SurfaceMesh& mesh, const std::string& path) { write_file(path, write_glb(mesh)); }

}  // namespace polymorph::io
