#pragma once
// Reading polymorphd's glb answers back in tests: chunks, the Draco display primitive.

#include <draco/compression/decode.h>

#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "harness.h"

namespace polymorph::test {

struct Glb {
  nlohmann::json json;
  std::string bin;
};

inline Glb parse_glb(const std::string& b) {
  if (b.size() < 20 || le32(b, 0) != 0x46546C67u || le32(b, 4) != 2 || le32(b, 8) != b.size())
    throw std::runtime_error("not a glb 2.0 file of the stated length");
  Glb g;
  size_t jl = le32(b, 12);
  if (le32(b, 16) != 0x4E4F534Au) throw std::runtime_error("first glb chunk is not JSON");
  g.json = nlohmann::json::parse(b.substr(20, jl));
  size_t at = 20 + jl;
  if (at + 8 <= b.size()) {
    size_t bl = le32(b, at);
    if (le32(b, at + 4) != 0x004E4942u) throw std::runtime_error("second glb chunk is not BIN");
    g.bin = b.substr(at + 8, bl);
  }
  return g;
}

/// The decoded display mesh: per Draco point its position and _VERTEX_ID; faces as point ids.
struct DisplayMesh {
  std::vector<std::array<float, 3>> positions;
  std::vector<float> vertex_id;
  std::vector<std::array<uint32_t, 3>> faces;
};

inline DisplayMesh decode_display_glb(const std::string& bytes) {
  Glb g = parse_glb(bytes);
  const auto& prim = g.json.at("meshes").at(0).at("primitives").at(0);
  const auto& ext = prim.at("extensions").at("KHR_draco_mesh_compression");
  const auto& view = g.json.at("bufferViews").at(ext.at("bufferView").get<size_t>());
  std::string draco_bytes = g.bin.substr(view.value("byteOffset", size_t(0)), view.at("byteLength").get<size_t>());
  draco::DecoderBuffer buf;
  buf.Init(draco_bytes.data(), draco_bytes.size());
  draco::Decoder dec;
  auto res = dec.DecodeMeshFromBuffer(&buf);
  if (!res.ok()) throw std::runtime_error(std::string("draco decode failed: ") + res.status().error_msg());
  std::unique_ptr<draco::Mesh> m = std::move(res).value();
  const draco::PointAttribute* pos = m->GetAttributeByUniqueId(ext.at("attributes").at("POSITION").get<uint32_t>());
  const draco::PointAttribute* vid = m->GetAttributeByUniqueId(ext.at("attributes").at("_VERTEX_ID").get<uint32_t>());
  if (!pos || !vid) throw std::runtime_error("draco attributes named by the glb are missing");
  DisplayMesh out;
  for (draco::PointIndex p(0); p < m->num_points(); ++p) {
    std::array<float, 3> x{};
    float id = 0;
    pos->GetMappedValue(p, x.data());
    vid->GetMappedValue(p, &id);
    out.positions.push_back(x);
    out.vertex_id.push_back(id);
  }
  for (draco::FaceIndex f(0); f < m->num_faces(); ++f) {
    const auto& face = m->face(f);
    out.faces.push_back({face[0].value(), face[1].value(), face[2].value()});
  }
  return out;
}

}  // namespace polymorph::test
