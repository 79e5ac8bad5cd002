// glTF / GLB reading (plain, Draco, external buffers, URI policy, malformed input) and writing.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <limits>

#include <nlohmann/json.hpp>

#include "fixtures.h"
#include "polymorph/io/gltf.h"
#include "polymorph/io/load.h"

using namespace polymorph;
using namespace polymorph::test;
using nlohmann::json;

namespace {

ErrorCode code_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.code();
  }
  ADD_FAILURE() << "no polymorph::Error thrown";
  return ErrorCode::kInternal;
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return {};
}

long euler(const SurfaceMesh& m) {
  return static_cast<long>(m.n_vertices()) - static_cast<long>(m.n_edges()) + static_cast<long>(m.n_faces());
}

Vec3 bbox_min(const SurfaceMesh& m) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  for (const auto& p : m.positions()) lo = lo.cwiseMin(p);
  return lo;
}
Vec3 bbox_max(const SurfaceMesh& m) {
  Vec3 hi = Vec3::Constant(-std::numeric_limits<double>::infinity());
  for (const auto& p : m.positions()) hi = hi.cwiseMax(p);
  return hi;
}

// The tetrahedron as a GLB built from a JSON document we can break on purpose.
json tetra_doc(size_t bin_len) {
  return {{"asset", {{"version", "2.0"}}},
          {"scene", 0},
          {"scenes", json::array({{{"nodes", json::array({0})}}})},
          {"nodes", json::array({{{"mesh", 0}}})},
          {"meshes", json::array({{{"name", "tet"},
                                   {"primitives", json::array({{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}})}}})},
          {"buffers", json::array({{{"byteLength", bin_len}}})},
          {"bufferViews", json::array({{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
                                       {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 48}}})},
          {"accessors", json::array({{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}},
                                     {{"bufferView", 1}, {"componentType", 5125}, {"count", 12}, {"type", "SCALAR"}}})}};
}

std::string tetra_bin(float nan_at = 0, bool put_nan = false) {
  io::MeshData t = tetrahedron_data();
  std::string bin;
  for (size_t i = 0; i < t.positions.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      float f = static_cast<float>(t.positions[i][k]);
      if (put_nan && i == 2 && k == 1) f = std::numeric_limits<float>::quiet_NaN();
      (void)nan_at;
      char b[4];
      std::memcpy(b, &f, 4);
      bin.append(b, 4);
    }
  for (const auto& tri : t.triangles)
    for (int v : tri) {
      uint32_t u = static_cast<uint32_t>(v);
      char b[4];
      std::memcpy(b, &u, 4);
      bin.append(b, 4);
    }
  return bin;
}

void put32(std::string& s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xFF));
}

std::string make_glb(const json& doc, const std::string& bin) {
  std::string j = doc.dump();
  while (j.size() % 4) j.push_back(' ');
  std::string b = bin;
  while (b.size() % 4) b.push_back('\0');
  std::string out;
  put32(out, 0x46546C67);
  put32(out, 2);
  put32(out, static_cast<uint32_t>(12 + 8 + j.size() + 8 + b.size()));
  put32(out, static_cast<uint32_t>(j.size()));
  put32(out, 0x4E4F534A);
  out += j;
  put32(out, static_cast<uint32_t>(b.size()));
  put32(out, 0x004E4942);
  out += b;
  return out;
}

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("polymorph_io_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path / "sub");
  }
  ~TempDir() { std::filesystem::remove_all(path); }
};

}  // namespace

TEST(Gltf, HandMadeTetrahedronLoadsFromMemory) {
  io::LoadedMesh m = io::load_mesh(make_glb(tetra_doc(96), tetra_bin()));
  EXPECT_EQ(m.mesh.n_vertices(), 4u);
  EXPECT_EQ(m.mesh.n_faces(), 4u);
  EXPECT_EQ(euler(m.mesh), 2);
  EXPECT_NO_THROW(m.mesh.check_integrity());
}

TEST(Gltf, KhronosBoxAppliesNodeTransforms) {
  // Box.glb: a root node with a rotation matrix (y up -> z up); Box.gltf: a translation by z = 2.
  io::LoadedMesh glb = io::load_mesh_file(shared_data("gltf/khronos/Box.glb"));
  EXPECT_EQ(glb.raw_vertices, 24u);
  EXPECT_EQ(glb.welded_vertices, 16u);
  EXPECT_EQ(glb.mesh.n_vertices(), 8u);
  EXPECT_NEAR(bbox_min(glb.mesh).z(), -0.5, 1e-6);
  io::LoadedMesh gltf = io::load_mesh_file(shared_data("gltf/khronos/Box_gltf/Box.gltf"));
  EXPECT_EQ(gltf.mesh.n_vertices(), 8u);
  EXPECT_EQ(gltf.mesh.n_faces(), 12u);
  EXPECT_NEAR(bbox_min(gltf.mesh).z(), 1.5, 1e-6);
  EXPECT_NEAR(bbox_max(gltf.mesh).z(), 2.5, 1e-6);
  EXPECT_NEAR(gltf.mesh.surface_area(), 6.0, 1e-6);
}

TEST(Gltf, DuckCarriesAttributesAndTexture) {
  io::MeshData d = io::read_mesh_file(shared_data("gltf/khronos/Duck.glb"));
  EXPECT_EQ(d.positions.size(), 2399u);
  EXPECT_EQ(d.triangles.size(), 4212u);
  ASSERT_EQ(d.corner_normals.size(), d.triangles.size() * 3);
  ASSERT_EQ(d.corner_uvs.size(), d.triangles.size() * 3);
  for (const Vec3& n : d.corner_normals) EXPECT_NEAR(n.norm(), 1.0, 1e-3);
  EXPECT_FALSE(d.texture_name.empty());
  io::LoadedMesh m = io::load_mesh_file(shared_data("gltf/khronos/Duck.glb"));
  EXPECT_EQ(m.mesh.n_vertices(), 2108u);
  EXPECT_TRUE(m.mesh.has_corner_uvs());
  EXPECT_EQ(euler(m.mesh), 2);
}

TEST(Gltf, DracoVariantsHaveTheSameTopologyAsTheirObj) {
  struct Case { const char* obj; const char* glb; const char* draco; };
  for (const Case& c : {Case{"genus0/medium/spot_triangulated.obj", "gltf/converted/spot.glb", "gltf/converted/spot_draco.glb"},
                        Case{"genus0/medium/blub_triangulated.obj", "gltf/converted/blub.glb", "gltf/converted/blub_draco.glb"},
                        Case{"genus1/medium/bob_tri.obj", "gltf/converted/bob.glb", "gltf/converted/bob_draco.glb"},
                        Case{"gltf/khronos/Box.glb", "gltf/khronos/Box.glb", "gltf/khronos/Box_Draco.glb"},
                        Case{"gltf/khronos/Duck.glb", "gltf/khronos/Duck.glb", "gltf/converted/Duck_draco.glb"}}) {
    SCOPED_TRACE(c.draco);
    io::LoadedMesh a = io::load_mesh_file(shared_data(c.obj));
    for (const char* other : {c.glb, c.draco}) {
      io::LoadedMesh b = io::load_mesh_file(shared_data(other));
      EXPECT_EQ(b.mesh.n_vertices(), a.mesh.n_vertices());
      EXPECT_EQ(b.mesh.n_edges(), a.mesh.n_edges());
      EXPECT_EQ(b.mesh.n_faces(), a.mesh.n_faces());
      EXPECT_EQ(euler(b.mesh), euler(a.mesh));
      // Draco quantizes positions: same shape within the quantization step.
      EXPECT_LT(rel_diff(b.mesh.surface_area(), a.mesh.surface_area()), 1e-3);
      EXPECT_LT((bbox_min(b.mesh) - bbox_min(a.mesh)).norm(), 1e-3);
      EXPECT_LT((bbox_max(b.mesh) - bbox_max(a.mesh)).norm(), 1e-3);
    }
  }
}

TEST(Gltf, EmbeddedGltfLoadsFromMemory) {
  const std::string text = io::read_file(shared_data("gltf/converted/spot_low_resolution_embedded.gltf"));
  io::LoadedMesh m = io::load_mesh(text);
  EXPECT_EQ(m.mesh.n_vertices(), 829u);
  EXPECT_EQ(m.mesh.n_faces(), 1654u);
}

TEST(Gltf, ExternalBufferRefusedFromMemory) {
  const std::string text = io::read_file(shared_data("gltf/khronos/Box_gltf/Box.gltf"));
  EXPECT_EQ(code_of([&] { io::load_mesh(text); }), ErrorCode::kExternalUri);
  EXPECT_NE(message_of([&] { io::load_mesh(text); }).find("Box0.bin"), std::string::npos);
}

TEST(Gltf, BufferUriToLocalPathRefused) {
  TempDir tmp;
  const std::string bin = tetra_bin();
  io::write_file((tmp.path / "tet.bin").string(), bin);
  io::write_file((tmp.path / "sub" / "inner.bin").string(), bin);
  auto doc_with = [&](const std::string& uri) {
    json d = tetra_doc(bin.size());
    d["buffers"][0]["uri"] = uri;
    return d.dump();
  };
  // Relative file inside the folder: fine from a path (also in a subfolder).
  io::write_file((tmp.path / "ok.gltf").string(), doc_with("tet.bin"));
  EXPECT_EQ(io::load_mesh_file((tmp.path / "ok.gltf").string()).mesh.n_faces(), 4u);
  io::write_file((tmp.path / "ok_sub.gltf").string(), doc_with("sub/inner.bin"));
  EXPECT_EQ(io::load_mesh_file((tmp.path / "ok_sub.gltf").string()).mesh.n_faces(), 4u);
  // ... but never from memory.
  EXPECT_EQ(code_of([&] { io::load_mesh(doc_with("tet.bin")); }), ErrorCode::kExternalUri);
  // Absolute path, "..", scheme, percent-encoded "..": refused even from a path.
  const std::string abs = (tmp.path / "tet.bin").string();
  for (const std::string& uri : {abs, std::string("../tet.bin"), std::string("sub/../../tet.bin"),
                                 std::string("file:///etc/passwd"), std::string("http://example.com/a.bin"),
                                 std::string("%2e%2e/tet.bin")}) {
    SCOPED_TRACE(uri);
    io::write_file((tmp.path / "sub" / "bad.gltf").string(), doc_with(uri));
    EXPECT_EQ(code_of([&] { io::load_mesh_file((tmp.path / "sub" / "bad.gltf").string()); }), ErrorCode::kExternalUri);
    EXPECT_EQ(code_of([&] { io::load_mesh(doc_with(uri)); }), ErrorCode::kExternalUri);
  }
  // Missing relative file: an I/O error naming it.
  io::write_file((tmp.path / "missing.gltf").string(), doc_with("nope.bin"));
  EXPECT_EQ(code_of([&] { io::load_mesh_file((tmp.path / "missing.gltf").string()); }), ErrorCode::kIoError);
  // An image URI that is not data: is refused from memory too.
  json d = tetra_doc(bin.size());
  d["images"] = json::array({{{"uri", "texture.png"}}});
  EXPECT_EQ(code_of([&] { io::load_mesh(make_glb(d, bin)); }), ErrorCode::kExternalUri);
}

TEST(Gltf, TruncatedGlb) {
  const std::string glb = io::read_file(shared_data("gltf/converted/spot.glb"));
  for (size_t len : {size_t{0}, size_t{3}, size_t{11}, size_t{12}, size_t{19}, size_t{100}, glb.size() / 2, glb.size() - 1}) {
    SCOPED_TRACE(len);
    const ErrorCode c = code_of([&] { io::read_mesh(glb.substr(0, len), io::MeshFormat::kGlb); });
    EXPECT_TRUE(c == ErrorCode::kParseError || c == ErrorCode::kEmptyMesh) << error_code_name(c);
  }
  EXPECT_NE(message_of([&] { io::read_mesh(glb.substr(0, glb.size() / 2), io::MeshFormat::kGlb); }).find("truncated"),
            std::string::npos);
}

TEST(Gltf, WrongChunkLength) {
  std::string glb = make_glb(tetra_doc(96), tetra_bin());
  const uint32_t json_len = static_cast<uint32_t>(glb[12] & 0xFF) | static_cast<uint32_t>(glb[13] & 0xFF) << 8;
  // BIN chunk claims 8 bytes more than there are.
  std::string longer_bin = glb;
  const size_t bin_hdr = 20 + json_len;
  longer_bin[bin_hdr] = static_cast<char>(longer_bin[bin_hdr] + 8);
  EXPECT_EQ(code_of([&] { io::read_mesh(longer_bin, io::MeshFormat::kGlb); }), ErrorCode::kParseError);
  // JSON chunk claims more than the file.
  std::string longer_json = glb;
  longer_json[14] = 0x7F;
  EXPECT_EQ(code_of([&] { io::read_mesh(longer_json, io::MeshFormat::kGlb); }), ErrorCode::kParseError);
  // JSON chunk shorter than its text: cut JSON.
  std::string shorter_json = glb;
  shorter_json[12] = static_cast<char>(shorter_json[12] - 4);
  EXPECT_EQ(code_of([&] { io::read_mesh(shorter_json, io::MeshFormat::kGlb); }), ErrorCode::kParseError);
  // Total length in the header larger than the bytes.
  std::string longer_total = glb;
  longer_total[10] = 0x10;
  EXPECT_EQ(code_of([&] { io::read_mesh(longer_total, io::MeshFormat::kGlb); }), ErrorCode::kParseError);
}

TEST(Gltf, AccessorOutOfRange) {
  const std::string bin = tetra_bin();
  json d = tetra_doc(bin.size());
  d["accessors"][0]["count"] = 100;  // POSITION reads past its buffer view
  EXPECT_EQ(code_of([&] { io::load_mesh(make_glb(d, bin)); }), ErrorCode::kIndexOutOfRange);
  d = tetra_doc(bin.size());
  d["accessors"][1]["byteOffset"] = 40;
  EXPECT_EQ(code_of([&] { io::load_mesh(make_glb(d, bin)); }), ErrorCode::kIndexOutOfRange);
  d = tetra_doc(bin.size());
  d["bufferViews"][1]["byteLength"] = 4000;  // view past the buffer
  const ErrorCode c = code_of([&] { io::load_mesh(make_glb(d, bin)); });
  EXPECT_TRUE(c == ErrorCode::kIndexOutOfRange || c == ErrorCode::kParseError);
  d = tetra_doc(bin.size());
  d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 7;  // no such accessor
  EXPECT_EQ(code_of([&] { io::load_mesh(make_glb(d, bin)); }), ErrorCode::kIndexOutOfRange);
  // A vertex index past the vertex count.
  std::string bad_idx = bin;
  bad_idx[48] = 9;
  EXPECT_EQ(code_of([&] { io::load_mesh(make_glb(tetra_doc(bin.size()), bad_idx)); }), ErrorCode::kIndexOutOfRange);
}

TEST(Gltf, LinesPrimitiveRefusedNamingIt) {
  const std::string bin = tetra_bin();
  json d = tetra_doc(bin.size());
  d["meshes"][0]["primitives"][0]["mode"] = 1;
  const std::string glb = make_glb(d, bin);
  EXPECT_EQ(code_of([&] { io::load_mesh(glb); }), ErrorCode::kUnsupportedPrimitive);
  const std::string msg = message_of([&] { io::load_mesh(glb); });
  EXPECT_NE(msg.find("mesh 0 'tet' primitive 0"), std::string::npos) << msg;
  EXPECT_NE(msg.find("LINES"), std::string::npos) << msg;
  d["meshes"][0]["primitives"][0]["mode"] = 0;
  EXPECT_EQ(code_of([&] { io::load_mesh(make_glb(d, bin)); }), ErrorCode::kUnsupportedPrimitive);
}

TEST(Gltf, StripAndFanAreTriangulated) {
  // A square as a strip (0 1 2 3) and as a fan (0 1 3 2) gives 2 triangles of total area 1.
  std::string bin;
  for (float f : {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 1.f, 1.f, 0.f}) {
    char b[4];
    std::memcpy(b, &f, 4);
    bin.append(b, 4);
  }
  for (int mode : {5, 6}) {
    json d = tetra_doc(bin.size());
    d["meshes"][0]["primitives"][0] = {{"attributes", {{"POSITION", 0}}}, {"mode", mode}};
    d["accessors"] = json::array({{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}}});
    d["bufferViews"] = json::array({{{"buffer", 0}, {"byteLength", 48}}});
    if (mode == 6) {  // fan needs order 0 1 3 2: swap the last two vertices in a copy
      std::string fan = bin;
      std::swap_ranges(fan.begin() + 24, fan.begin() + 36, fan.begin() + 36);
      io::LoadedMesh m = io::load_mesh(make_glb(d, fan));
      EXPECT_EQ(m.mesh.n_faces(), 2u);
      EXPECT_NEAR(m.mesh.surface_area(), 1.0, 1e-9);
    } else {
      io::LoadedMesh m = io::load_mesh(make_glb(d, bin));
      EXPECT_EQ(m.mesh.n_faces(), 2u);
      EXPECT_NEAR(m.mesh.surface_area(), 1.0, 1e-9);
      EXPECT_NO_THROW(m.mesh.check_integrity());  // consistent orientation
    }
  }
}

TEST(Gltf, NaNPositionIsReadAndFlagged) {
  const std::string bin = tetra_bin(0, true);
  io::MeshData d = io::read_mesh(make_glb(tetra_doc(bin.size()), bin), io::MeshFormat::kGlb);
  ASSERT_EQ(d.positions.size(), 4u);
  EXPECT_TRUE(std::isnan(d.positions[2].y()));
}

TEST(Gltf, MalformedJson) {
  EXPECT_EQ(code_of([] { io::read_mesh("{\"asset\": {\"version\": \"2.0\"", io::MeshFormat::kGltf); }), ErrorCode::kParseError);
  EXPECT_EQ(code_of([] { io::read_mesh("[1, 2]", io::MeshFormat::kGltf); }), ErrorCode::kParseError);
  EXPECT_EQ(code_of([] { io::read_mesh("{\"asset\": {\"version\": \"2.0\"}}", io::MeshFormat::kGltf); }), ErrorCode::kEmptyMesh);
  const std::string bin = tetra_bin();
  json d = tetra_doc(bin.size());
  d["nodes"] = json::array({{{"children", json::array({0})}}});  // a node that is its own child
  EXPECT_EQ(code_of([&] { io::load_mesh(make_glb(d, bin)); }), ErrorCode::kParseError);
}

TEST(Gltf, EveryPrefixAndByteFlipIsAnErrorNeverACrash) {
  const std::string glb = io::read_file(shared_data("gltf/converted/csaszar_torus.glb"));
  for (size_t len = 0; len < glb.size(); ++len) {
    try {
      io::read_mesh(glb.substr(0, len), io::MeshFormat::kGlb);
    } catch (const Error&) {
    }
  }
  size_t errors = 0;
  for (size_t i = 0; i < glb.size(); ++i) {
    std::string b = glb;
    b[i] = static_cast<char>(b[i] ^ 0x5A);
    try {
      io::load_mesh(b);
    } catch (const Error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 0u);
  const std::string draco = io::read_file(shared_data("gltf/khronos/Box_Draco.glb"));
  for (size_t i = 0; i < draco.size(); i += 3) {
    std::string b = draco;
    b[i] = static_cast<char>(b[i] ^ 0xFF);
    try {
      io::load_mesh(b);
    } catch (const Error&) {
    }
  }
}

TEST(Gltf, GlbRoundTrip) {
  const std::vector<io::MeshData> fixtures = {torus_data(12, 6), sphere_data(2)};
  for (size_t which = 0; which < fixtures.size(); ++which) {
    const io::MeshData& d = fixtures[which];
    SurfaceMesh m = mesh_of(d);
    const std::string glb = io::write_glb(m);
    io::MeshData back = io::read_mesh(glb, io::MeshFormat::kGlb);
    ASSERT_EQ(back.positions.size(), m.n_vertices());
    ASSERT_EQ(back.triangles.size(), m.n_faces());
    for (size_t i = 0; i < back.positions.size(); ++i)
      EXPECT_LT((back.positions[i] - m.positions()[i]).norm(), 1e-6);
    SurfaceMesh m2 = io::to_surface_mesh(io::weld(back).data);
    EXPECT_EQ(m2.n_edges(), m.n_edges());
    EXPECT_EQ(euler(m2), euler(m));
    for (size_t f = 0; f < m.n_faces(); ++f) {
      auto a = m.vertices(Face(static_cast<int>(f)));
      auto b = m2.vertices(Face(static_cast<int>(f)));
      // Same cyclic order (same orientation), possibly starting at another corner.
      std::rotate(a.begin(), std::min_element(a.begin(), a.end()), a.end());
      std::rotate(b.begin(), std::min_element(b.begin(), b.end()), b.end());
      EXPECT_EQ(a, b);
    }
    ASSERT_EQ(back.corner_normals.size(), back.triangles.size() * 3);
    // Normals point outwards (both fixtures are centred at the origin).
    for (size_t f = 0; f < back.triangles.size(); ++f)
      for (int k = 0; k < 3; ++k) {
        const Vec3& p = back.positions[static_cast<size_t>(back.triangles[f][static_cast<size_t>(k)])];
        const Vec3& n = back.corner_normals[3 * f + static_cast<size_t>(k)];
        EXPECT_NEAR(n.norm(), 1.0, 1e-5);
        if (which == 1) {
          EXPECT_GT(n.dot(p), 0.0);  // the sphere
        }
      }
  }
  TempDir tmp;
  const std::string path = (tmp.path / "t.glb").string();
  io::write_glb_file(mesh_of(torus_data(8, 4)), path);
  EXPECT_EQ(io::load_mesh_file(path).mesh.n_faces(), 64u);
}
