#include "polymorph/export/texture.h"

#include <cstdint>
#include <cstring>

#include <nlohmann/json.hpp>

#include "polymorph/core/error.h"

namespace polymorph::exporter {
namespace {

using nlohmann::json;

[[noreturn]] void fail(const std::string& what) { throw Error(ErrorCode::kParseError, "glTF texture: " + what); }

std::uint32_t u32_at(std::string_view s, size_t off) {
  if (off + 4 > s.size()) fail("GLB truncated at byte " + std::to_string(off));
  std::uint32_t v;
  std::memcpy(&v, s.data() + off, 4);
  return v;
}

// Standard base64 (RFC 4648, with or without padding); whitespace is not allowed in data: URIs.
std::string base64_decode(std::string_view in, const std::string& what) {
  auto value = [&](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  while (!in.empty() && in.back() == '=') in.remove_suffix(1);
  std::string out;
  out.reserve(in.size() * 3 / 4);
  std::uint32_t acc = 0;
  int bits = 0;
  for (char c : in) {
    const int v = value(c);
    if (v < 0) fail(what + ": invalid base64 character");
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<char>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

// Payload of a data: URI ("data:[mime][;base64],payload"); sets *mime.
std::string data_uri(std::string_view uri, std::string* mime, const std::string& what) {
  const size_t comma = uri.find(',');
  if (comma == std::string_view::npos) fail(what + ": data: URI without ','");
  const std::string_view head = uri.substr(5, comma - 5);
  const size_t semi = head.find(';');
  if (mime) *mime = std::string(head.substr(0, semi));
  if (head.find(";base64") == std::string_view::npos) fail(what + ": data: URI is not base64");
  return base64_decode(uri.substr(comma + 1), what);
}

const json* element(const json& doc, const char* array, const json& index, const std::string& what) {
  if (!index.is_number_integer()) return nullptr;
  const auto i = index.get<long long>();
  if (!doc.contains(array) || !doc[array].is_array() || i < 0 || static_cast<size_t>(i) >= doc[array].size())
    fail(what + " refers to " + array + "[" + std::to_string(i) + "], which does not exist");
  return &doc[array][static_cast<size_t>(i)];
}

}  // namespace

std::string sniff_image_mime(std::string_view b) {
  if (b.size() >= 8 && std::memcmp(b.data(), "\x89PNG\r\n\x1a\n", 8) == 0) return "image/png";
  if (b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF && static_cast<unsigned char>(b[1]) == 0xD8 &&
      static_cast<unsigned char>(b[2]) == 0xFF)
    return "image/jpeg";
  return {};
}

std::optional<GltfTexture> find_base_color_texture(std::string_view bytes, bool binary) {
  std::string_view json_text = bytes, bin;
  if (binary) {
    if (u32_at(bytes, 0) != 0x46546C67u) fail("not a GLB (magic)");
    if (u32_at(bytes, 4) != 2) fail("GLB version " + std::to_string(u32_at(bytes, 4)) + " (expected 2)");
    const size_t total = std::min<size_t>(u32_at(bytes, 8), bytes.size());
    size_t off = 12;
    bool have_json = false;
    while (off + 8 <= total) {
      const std::uint32_t len = u32_at(bytes, off), type = u32_at(bytes, off + 4);
      if (off + 8 + len > total) fail("GLB chunk at byte " + std::to_string(off) + " runs past the end");
      const std::string_view chunk = bytes.substr(off + 8, len);
      if (type == 0x4E4F534Au && !have_json) json_text = chunk, have_json = true;
      else if (type == 0x004E4942u && bin.empty()) bin = chunk;
      off += 8 + ((len + 3u) & ~3u);
    }
    if (!have_json) fail("GLB without a JSON chunk");
  }
  json doc;
  try {
    doc = json::parse(json_text);
  } catch (const json::exception& e) {
    fail(std::string("JSON: ") + e.what());
  }
  if (!doc.is_object() || !doc.contains("meshes") || !doc["meshes"].is_array()) return std::nullopt;

  // The first primitive whose material has a base color texture with an image.
  const json* image = nullptr;
  int image_index = -1;
  for (size_t mi = 0; mi < doc["meshes"].size() && !image; ++mi) {
    const json& mesh = doc["meshes"][mi];
    if (!mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
    for (size_t pi = 0; pi < mesh["primitives"].size() && !image; ++pi) {
      const json& prim = mesh["primitives"][pi];
      const std::string where = "meshes[" + std::to_string(mi) + "].primitives[" + std::to_string(pi) + "]";
      const json* mat = element(doc, "materials", prim.value("material", json()), where);
      if (!mat || !mat->contains("pbrMetallicRoughness")) continue;
      const json& pbr = (*mat)["pbrMetallicRoughness"];
      if (!pbr.contains("baseColorTexture")) continue;
      const json* tex = element(doc, "textures", pbr["baseColorTexture"].value("index", json()), where + " material");
      if (!tex) continue;
      const json src = tex->value("source", json());
      image = element(doc, "images", src, where + " texture");
      if (image) image_index = src.get<int>();
    }
  }
  if (!image) return std::nullopt;

  GltfTexture out;
  out.image = image_index;
  const std::string what = "images[" + std::to_string(image_index) + "]";
  const std::string uri = image->value("uri", std::string());
  out.name = image->value("name", std::string());
  if (out.name.empty()) out.name = !uri.empty() && uri.rfind("data:", 0) != 0 ? uri : "image " + std::to_string(image_index);
  std::string mime = image->value("mimeType", std::string());
  if (!uri.empty()) {
    if (uri.rfind("data:", 0) != 0) {
      out.uri = uri;  // a separate file: the caller reads it
      return out;
    }
    std::string uri_mime;
    out.data.bytes = data_uri(uri, &uri_mime, what);
    if (mime.empty()) mime = uri_mime;
  } else if (image->contains("bufferView")) {
    const json* view = element(doc, "bufferViews", (*image)["bufferView"], what);
    if (!view) fail(what + ": bufferView is not an index");
    const json* buffer = element(doc, "buffers", view->value("buffer", json()), what + " bufferView");
    if (!buffer) fail(what + ": its bufferView has no buffer");
    std::string decoded;
    std::string_view data;
    const std::string buri = buffer->value("uri", std::string());
    if (buri.empty()) {
      if (!binary) fail(what + ": buffer without a URI outside a GLB");
      data = bin;
    } else if (buri.rfind("data:", 0) == 0) {
      decoded = data_uri(buri, nullptr, what + " buffer");
      data = decoded;
    } else {
      out.problem = "the image is a bufferView of the separate buffer file " + buri;
      return out;
    }
    const auto offset = view->value("byteOffset", std::size_t{0});
    const auto length = view->value("byteLength", std::size_t{0});
    if (offset > data.size() || length > data.size() - offset)
      fail(what + ": bufferView bytes " + std::to_string(offset) + "+" + std::to_string(length) + " outside its buffer of " +
           std::to_string(data.size()));
    out.data.bytes = std::string(data.substr(offset, length));
  } else {
    fail(what + " has neither uri nor bufferView");
  }
  const std::string sniffed = sniff_image_mime(out.data.bytes);
  if (mime != "image/png" && mime != "image/jpeg") mime = sniffed;
  if (mime.empty())
    throw Error(ErrorCode::kUnsupportedFormat, "glTF texture: " + what + " (" + out.name + ") is neither PNG nor JPEG");
  out.data.mime_type = mime;
  return out;
}

}  // namespace polymorph::exporter
