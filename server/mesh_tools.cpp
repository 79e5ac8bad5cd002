#include "mesh_tools.h"

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

namespace polymorph::server {

namespace {

int find_root(std::vector<int>& parent, int x) {
  while (parent[static_cast<size_t>(x)] != x) {
    parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    x = parent[static_cast<size_t>(x)];
  }
  return x;
}

void append_u32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}

}  // namespace

nlohmann::json mesh_info(const io::LoadedMesh& loaded) {
  const SurfaceMesh& m = loaded.mesh;
  const size_t nv = m.n_vertices(), nf = m.n_faces(), ne = m.n_edges();
  // Components over vertices joined by edges.
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  size_t boundary_halfedges = 0;
  for (size_t h = 0; h < m.n_halfedges(); ++h) {
    Halfedge he(static_cast<int>(h));
    if (m.is_boundary(he)) ++boundary_halfedges;
    int a = find_root(parent, m.from_vertex(he).idx()), b = find_root(parent, m.to_vertex(he).idx());
    if (a != b) parent[static_cast<size_t>(a)] = b;
  }
  size_t components = 0;
  for (size_t v = 0; v < nv; ++v)
    if (find_root(parent, static_cast<int>(v)) == static_cast<int>(v)) ++components;
  const bool closed = boundary_halfedges == 0 && nf > 0;
  // chi = V - E + F = 2C - 2g for closed surfaces.
  const long chi = static_cast<long>(nv) - static_cast<long>(ne) + static_cast<long>(nf);
  long genus = 0;
  if (closed) genus = std::max(0L, (2 * static_cast<long>(components) - chi) / 2);

  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3& p : m.positions()) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (nv == 0) lo = hi = Vec3::Zero();

  nlohmann::json problems = nlohmann::json::array();
  if (!closed && nf > 0)
    problems.push_back({{"code", "open_boundary"},
                        {"message", "the surface has " + std::to_string(boundary_halfedges) + " boundary edges"}});
  if (components > 1)
    problems.push_back({{"code", "multiple_components"},
                        {"message", "the surface has " + std::to_string(components) + " components"}});
  if (nf == 0) problems.push_back({{"code", "empty_mesh"}, {"message", "the mesh has no triangles"}});

  return {{"vertices", nv},
          {"faces", nf},
          {"edges", ne},
          {"genus", genus},
          {"closed", closed},
          {"manifold", true},  // SurfaceMesh::from_triangles refuses non-manifold input
          {"components", components},
          {"area", m.surface_area()},
          {"bbox", {{"min", {lo.x(), lo.y(), lo.z()}}, {"max", {hi.x(), hi.y(), hi.z()}}}},
          {"welded_vertices", loaded.welded_vertices},
          {"problems", problems}};
}

void require_morphable(const nlohmann::json& info, const std::string& name) {
  if (info.at("faces").get<size_t>() == 0) throw Error(ErrorCode::kEmptyMesh, name + " has no triangles");
  if (!info.at("closed").get<bool>())
    throw Error(ErrorCode::kOpenBoundary, name + " is not closed: " + info["problems"][0]["message"].get<std::string>(),
                {{"problems", info["problems"]}});
  if (info.at("components").get<size_t>() != 1)
    throw Error(ErrorCode::kMultipleComponents,
                name + " has " + std::to_string(info["components"].get<size_t>()) + " components; one closed piece is needed");
}

std::string geometry_glb(const SurfaceMesh& mesh, int position_bits) {
  const size_t nv = mesh.n_vertices(), nf = mesh.n_faces();
  draco::Mesh dm;
  dm.set_num_points(static_cast<uint32_t>(nv));
  draco::GeometryAttribute pos;
  pos.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, sizeof(float) * 3, 0);
  const int pos_att = dm.AddAttribute(pos, true, static_cast<uint32_t>(nv));
  draco::GeometryAttribute vid;
  vid.Init(draco::GeometryAttribute::GENERIC, nullptr, 1, draco::DT_FLOAT32, false, sizeof(float), 0);
  const int vid_att = dm.AddAttribute(vid, true, static_cast<uint32_t>(nv));
  std::array<double, 3> lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  for (size_t i = 0; i < nv; ++i) {
    const Vec3& p = mesh.position(Vertex(static_cast<int>(i)));
    float xyz[3] = {static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
    for (int k = 0; k < 3; ++k) {
      lo[static_cast<size_t>(k)] = std::min(lo[static_cast<size_t>(k)], double(xyz[k]));
      hi[static_cast<size_t>(k)] = std::max(hi[static_cast<size_t>(k)], double(xyz[k]));
    }
    float id = static_cast<float>(i);
    dm.attribute(pos_att)->SetAttributeValue(draco::AttributeValueIndex(static_cast<uint32_t>(i)), xyz);
    dm.attribute(vid_att)->SetAttributeValue(draco::AttributeValueIndex(static_cast<uint32_t>(i)), &id);
  }
  for (size_t f = 0; f < nf; ++f) {
    auto vs = mesh.vertices(Face(static_cast<int>(f)));
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[static_cast<size_t>(k)] = draco::PointIndex(static_cast<uint32_t>(vs[static_cast<size_t>(k)].idx()));
    dm.AddFace(face);
  }
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, position_bits);
  enc.SetSpeedOptions(5, 5);
  draco::EncoderBuffer buf;
  draco::Status st = enc.EncodeMeshToBuffer(dm, &buf);
  if (!st.ok()) throw Error(ErrorCode::kExportFailed, std::string("draco encoding of the display mesh failed: ") + st.error_msg());
  const uint32_t pos_uid = dm.attribute(pos_att)->unique_id(), vid_uid = dm.attribute(vid_att)->unique_id();

  std::string bin(buf.data(), buf.size());
  while (bin.size() % 4) bin.push_back('\0');
  using nlohmann::json;
  json gltf;
  gltf["asset"] = {{"version", "2.0"}, {"generator", "polymorphd"}};
  gltf["extensionsUsed"] = json::array({"KHR_draco_mesh_compression"});
  gltf["extensionsRequired"] = json::array({"KHR_draco_mesh_compression"});
  gltf["scene"] = 0;
  gltf["scenes"] = json::array({json{{"nodes", json::array({0})}}});
  gltf["nodes"] = json::array({json{{"mesh", 0}}});
  gltf["buffers"] = json::array({json{{"byteLength", bin.size()}}});
  gltf["bufferViews"] = json::array({json{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", buf.size()}}});
  json acc_pos = {{"componentType", 5126}, {"count", nv}, {"type", "VEC3"}, {"min", lo}, {"max", hi}};
  json acc_vid = {{"componentType", 5126}, {"count", nv}, {"type", "SCALAR"}};
  json acc_idx = {{"componentType", nv > 65535 ? 5125 : 5123}, {"count", 3 * nf}, {"type", "SCALAR"}};
  gltf["accessors"] = json::array({acc_pos, acc_vid, acc_idx});
  json draco_ext = {{"bufferView", 0}, {"attributes", {{"POSITION", pos_uid}, {"_VERTEX_ID", vid_uid}}}};
  json prim = {{"attributes", {{"POSITION", 0}, {"_VERTEX_ID", 1}}}, {"indices", 2}, {"mode", 4}};
  prim["extensions"]["KHR_draco_mesh_compression"] = draco_ext;
  gltf["meshes"] = json::array({json{{"primitives", json::array({prim})}}});
  std::string text = gltf.dump();
  while (text.size() % 4) text.push_back(' ');
  std::string out;
  out.reserve(12 + 8 + text.size() + 8 + bin.size());
  append_u32(out, 0x46546C67u);  // "glTF"
  append_u32(out, 2);
  append_u32(out, static_cast<uint32_t>(12 + 8 + text.size() + 8 + bin.size()));
  append_u32(out, static_cast<uint32_t>(text.size()));
  append_u32(out, 0x4E4F534Au);  // "JSON"
  out += text;
  append_u32(out, static_cast<uint32_t>(bin.size()));
  append_u32(out, 0x004E4942u);  // "BIN\0"
  out += bin;
  return out;
}

}  // namespace polymorph::server
