// Loading every shared mesh against its manifest, OFF and PLY, bad inputs, load_for_morphing,
// and the `polymorph info` command.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "fixtures.h"
#include "polymorph/io/load.h"
#include "polymorph/io/obj.h"
#include "polymorph/io/off.h"
#include "polymorph/io/ply.h"
#include "polymorph/mesh/validate.h"

using namespace polymorph;
using namespace polymorph::test;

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

bool is_gltf(const std::string& f) { return f.find(".gl") != std::string::npos; }

// --- writers for the OFF / PLY tests ---
std::string to_off(const io::MeshData& d, bool colors) {
  std::ostringstream os;
  os.precision(17);
  os << (colors ? "COFF" : "OFF") << "\n# written by io_test\n" << d.positions.size() << ' ' << d.triangles.size() << " 0\n";
  for (size_t i = 0; i < d.positions.size(); ++i) {
    const Vec3& p = d.positions[i];
    os << p.x() << ' ' << p.y() << "  " << p.z();
    if (colors) os << ' ' << (i * 7) % 256 << ' ' << (i * 13) % 256 << ' ' << (i * 29) % 256 << " 255";
    os << '\n';
  }
  for (const auto& t : d.triangles) os << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  return os.str();
}

enum class PlyKind { kAscii, kLittle, kBig };

template <class T>
void put(std::string& s, T v, bool big) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big) std::reverse(b, b + sizeof(T));
  s.append(b, sizeof(T));
}

// Vertices as double x,y,z + uchar colors; faces as uchar-count int lists, with a quad when
// `quads` pairs triangles 0/1 (they must share an edge in order (a b c) (a c d)).
std::string to_ply(const io::MeshData& d, PlyKind kind) {
  std::ostringstream h;
  h << "ply\nformat " << (kind == PlyKind::kAscii ? "ascii" : kind == PlyKind::kLittle ? "binary_little_endian" : "binary_big_endian")
    << " 1.0\ncomment test\nelement vertex " << d.positions.size()
    << "\nproperty double x\nproperty double y\nproperty double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
    << "element face " << d.triangles.size() << "\nproperty list uchar int vertex_indices\nproperty float quality\n"
    << "element extra 2\nproperty list uchar float junk\nend_header\n";
  std::string s = h.str();
  const bool big = kind == PlyKind::kBig;
  if (kind == PlyKind::kAscii) {
    std::ostringstream os;
    os.precision(17);
    for (size_t i = 0; i < d.positions.size(); ++i)
      os << d.positions[i].x() << ' ' << d.positions[i].y() << ' ' << d.positions[i].z() << ' ' << i % 256 << " 0 255\n";
    for (const auto& t : d.triangles) os << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << " 0.5\n";
    os << "2 1 2\n0\n";
    return s + os.str();
  }
  for (size_t i = 0; i < d.positions.size(); ++i) {
    for (int k = 0; k < 3; ++k) put<double>(s, d.positions[i][k], big);
    put<uint8_t>(s, static_cast<uint8_t>(i % 256), big);
    put<uint8_t>(s, 0, big);
    put<uint8_t>(s, 255, big);
  }
  for (const auto& t : d.triangles) {
    put<uint8_t>(s, 3, big);
    for (int v : t) put<int32_t>(s, v, big);
    put<float>(s, 0.5f, big);
  }
  put<uint8_t>(s, 2, big);
  put<float>(s, 1.f, big);
  put<float>(s, 2.f, big);
  put<uint8_t>(s, 0, big);
  return s;
}

void expect_same_mesh(const io::MeshData& a, const io::MeshData& b) {
  ASSERT_EQ(a.positions.size(), b.positions.size());
  ASSERT_EQ(a.triangles.size(), b.triangles.size());
  for (size_t i = 0; i < a.positions.size(); ++i) ASSERT_LT((a.positions[i] - b.positions[i]).norm(), 1e-12) << i;
  for (size_t f = 0; f < a.triangles.size(); ++f) ASSERT_EQ(a.triangles[f], b.triangles[f]) << f;
}

struct CliResult {
  int exit_code = -1;
  std::string out;
};

CliResult run_cli(const std::string& args) {
  const std::string err = (std::filesystem::temp_directory_path() / "polymorph_io_test_stderr.txt").string();
  CliResult r;
  FILE* p = popen((std::string(POLYMORPH_CLI) + " " + args + " 2>" + err).c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace

TEST(Manifest, EveryMeshMatchesItsCounts) {
  const auto rows = read_manifest();
  ASSERT_GE(rows.size(), 45u);
  for (const ManifestRow& row : rows) {
    SCOPED_TRACE(row.file);
    io::MeshInspection in = io::inspect_mesh_file(shared_data(row.file));
    const MeshReport& r = in.report;
    // The manifest counts referenced vertices (after welding by position for glTF) and the
    // file's polygons (before triangulation).
    EXPECT_EQ(r.vertices, row.verts);
    EXPECT_EQ(in.source_faces, row.faces);
    EXPECT_EQ(r.closed, row.closed);
    EXPECT_EQ(r.components, row.components);
    EXPECT_EQ(r.genus, row.genus);
    EXPECT_TRUE(r.manifold);
    EXPECT_TRUE(r.oriented);
    if (!is_gltf(row.file)) {
      EXPECT_EQ(r.welded_vertices, 0u);  // OBJ vertices are already shared
    }
    EXPECT_EQ(in.raw_vertices, r.vertices + r.welded_vertices + r.unreferenced_vertices);
    EXPECT_GT(r.area, 0.0);
    const bool negative = row.file.rfind("negative/", 0) == 0;
    if (!negative || row.genus != 0) {
      EXPECT_TRUE(r.usable()) << (r.problems.empty() ? "" : r.problems[0].message);
      // Usable meshes build as halfedge meshes with the same counts.
      io::LoadedMesh m = io::load_for_morphing_file(shared_data(row.file));
      EXPECT_EQ(m.mesh.n_vertices(), row.verts);
      EXPECT_EQ(m.mesh.n_edges(), r.edges);
      EXPECT_NO_THROW(m.mesh.check_integrity());
    }
  }
}

TEST(Manifest, BoundingBoxesMatchDetails) {
  std::ifstream in(shared_data("MANIFEST.details.tsv"));
  std::string line;
  std::getline(in, line);
  size_t checked = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> col;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, '\t');) col.push_back(c);
    ASSERT_EQ(col.size(), 18u);
    SCOPED_TRACE(col[0]);
    const MeshReport r = io::inspect_mesh_file(shared_data(col[0])).report;
    std::stringstream lo(col[16]), hi(col[17]);
    for (int k = 0; k < 3; ++k) {
      double a, b;
      lo >> a;
      hi >> b;
      // The details file rounds to 5 significant digits.
      EXPECT_NEAR(r.bbox_min[k], a, 1e-4 * std::max(1.0, std::abs(a)));
      EXPECT_NEAR(r.bbox_max[k], b, 1e-4 * std::max(1.0, std::abs(b)));
    }
    EXPECT_EQ(r.euler, std::stol(col[12]));
    EXPECT_EQ(r.boundary_loops, std::stoul(col[11]));
    EXPECT_EQ(r.faces, std::stoul(col[4]));  // triangles
    ++checked;
  }
  EXPECT_GE(checked, 45u);
}

TEST(Negative, EveryFileIsRefusedWithTheRightCode) {
  struct Case { const char* file; ErrorCode code; };
  for (const Case& c : {Case{"negative/cube_no_bottom.obj", ErrorCode::kOpenBoundary},
                        Case{"negative/plane_holes.obj", ErrorCode::kOpenBoundary},
                        Case{"negative/stanford-bunny_with_holes.obj", ErrorCode::kOpenBoundary},
                        Case{"negative/human_neutral.obj", ErrorCode::kMultipleComponents}}) {
    SCOPED_TRACE(c.file);
    EXPECT_EQ(code_of([&] { io::load_for_morphing_file(shared_data(c.file)); }), c.code);
  }
  // human_neutral is also open; plane_holes has 27 holes.
  EXPECT_TRUE(io::inspect_mesh_file(shared_data("negative/human_neutral.obj")).report.has(ErrorCode::kOpenBoundary));
  EXPECT_EQ(io::inspect_mesh_file(shared_data("negative/plane_holes.obj")).report.boundary_loops, 27u);
  // The skull is a fine mesh of genus 2: refused against any genus-0 or genus-1 partner.
  io::LoadedMesh skull = io::load_for_morphing_file(shared_data("negative/skull_low_resolution.obj"));
  const MeshReport skull_report = validate(skull.mesh);
  EXPECT_EQ(skull_report.genus, 2);
  for (const char* partner : {"genus0/small/spot_dec300.obj", "genus1/small/bob_dec300.obj"}) {
    io::LoadedMesh p = io::load_for_morphing_file(shared_data(partner));
    const MeshReport partner_report = validate(p.mesh);
    EXPECT_FALSE(homeomorphic(skull_report, partner_report).ok);
    EXPECT_EQ(code_of([&] { require_homeomorphic(skull_report, partner_report); }), ErrorCode::kNotHomeomorphic);
  }
}

TEST(Off, ReadsWhatWeWriteAndMatchesObj) {
  io::MeshData obj = io::read_mesh_file(shared_data("genus0/small/spot_dec300.obj"));
  io::MeshData off = io::read_off(to_off(obj, false));
  expect_same_mesh(obj, off);
  io::MeshData coff = io::read_mesh(to_off(obj, true), io::MeshFormat::kAuto);
  expect_same_mesh(obj, coff);
  ASSERT_EQ(coff.corner_colors.size(), coff.triangles.size() * 3);
  const int v = coff.triangles[5][1];
  EXPECT_NEAR(coff.corner_colors[16][0], ((v * 7) % 256) / 255.0, 1e-12);
  EXPECT_NEAR(coff.corner_colors[16][3], 1.0, 1e-12);
}

TEST(Off, PolygonsNormalsAndHeaderForms) {
  // A cube of 6 quads, header and counts on one line, with normals (NOFF) and comments.
  const std::string cube =
      "NOFF 8 6 12\n"
      "-1 -1 -1 0 0 -1\n 1 -1 -1 0 0 -1\n 1 1 -1 0 0 -1\n-1 1 -1 0 0 -1 # comment\n"
      "-1 -1 1 0 0 1\n1 -1 1 0 0 1\n1 1 1 0 0 1\n-1 1 1 0 0 1\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";
  io::MeshData d = io::read_off(cube);
  EXPECT_EQ(d.source_faces, 6u);
  EXPECT_EQ(d.triangles.size(), 12u);
  EXPECT_EQ(d.corner_normals.size(), 36u);
  MeshReport r = validate(io::weld(d).data);
  EXPECT_TRUE(r.usable());
  EXPECT_EQ(r.genus, 0);
  EXPECT_NEAR(r.area, 24.0, 1e-12);
  EXPECT_EQ(code_of([] { io::read_off("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n"); }), ErrorCode::kIndexOutOfRange);
  EXPECT_EQ(code_of([] { io::read_off("OFF\n3 1 0\n0 0 0\n1 0 0\n"); }), ErrorCode::kParseError);
  EXPECT_EQ(code_of([] { io::read_off("OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n"); }), ErrorCode::kParseError);
  EXPECT_EQ(code_of([] { io::read_off("OFF BINARY\n"); }), ErrorCode::kUnsupportedFormat);
  EXPECT_EQ(code_of([] { io::read_off("OFF\n99999999999 1 0\n"); }), ErrorCode::kParseError);
}

TEST(Ply, AsciiAndBinaryBothEndiansMatchObj) {
  io::MeshData obj = io::read_mesh_file(shared_data("genus1/small/torus_16x8.obj"));
  for (PlyKind kind : {PlyKind::kAscii, PlyKind::kLittle, PlyKind::kBig}) {
    SCOPED_TRACE(static_cast<int>(kind));
    const std::string bytes = to_ply(obj, kind);
    io::MeshData ply = io::read_mesh(bytes, io::MeshFormat::kAuto);
    expect_same_mesh(obj, ply);
    ASSERT_EQ(ply.corner_colors.size(), ply.triangles.size() * 3);
    const int v = ply.triangles[3][2];
    EXPECT_NEAR(ply.corner_colors[11][0], (v % 256) / 255.0, 1e-12);
    EXPECT_NEAR(ply.corner_colors[11][2], 1.0, 1e-12);
    MeshReport r = validate(io::weld(ply).data);
    EXPECT_EQ(r.genus, 1);
    EXPECT_TRUE(r.usable());
    // Truncated binary or ASCII body: an error, never a crash.
    for (size_t cut : {bytes.size() - 3, bytes.size() / 2, bytes.find("end_header") + 11}) {
      const ErrorCode c = code_of([&] { io::read_ply(bytes.substr(0, cut)); });
      EXPECT_EQ(c, ErrorCode::kParseError);
    }
  }
}

TEST(Ply, QuadsNormalsUvAndErrors) {
  const std::string quad =
      "ply\r\nformat ascii 1.0\r\nelement vertex 4\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
      "property float nx\r\nproperty float ny\r\nproperty float nz\r\nproperty float s\r\nproperty float t\r\n"
      "element face 1\r\nproperty list uchar uint vertex_index\r\nend_header\r\n"
      "0 0 0 0 0 1 0 0\r\n1 0 0 0 0 1 1 0\r\n1 1 0 0 0 1 1 1\r\n0 1 0 0 0 1 0 1\r\n4 0 1 2 3\r\n";
  io::MeshData d = io::read_ply(quad);
  EXPECT_EQ(d.triangles.size(), 2u);
  EXPECT_EQ(d.source_faces, 1u);
  ASSERT_EQ(d.corner_uvs.size(), 6u);
  EXPECT_EQ(d.corner_uvs[4], Vec2(1, 1));  // triangle 1 = (0 2 3): corner 1 is vertex 2
  EXPECT_EQ(d.corner_normals[0], Vec3(0, 0, 1));
  std::string bad = quad;
  bad.replace(bad.find("4 0 1 2 3"), 9, "4 0 1 2 9");
  EXPECT_EQ(code_of([&] { io::read_ply(bad); }), ErrorCode::kIndexOutOfRange);
  EXPECT_EQ(code_of([] { io::read_ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"); }), ErrorCode::kParseError);
  EXPECT_EQ(code_of([] { io::read_ply("ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n"); }),
            ErrorCode::kParseError);
  EXPECT_EQ(code_of([] { io::read_ply("ply\nformat ascii 1.0\nelement vertex 1\nproperty quaternion x\nend_header\n"); }),
            ErrorCode::kParseError);
}

TEST(BadInput, EmptyFileNaNAndGarbage) {
  EXPECT_EQ(code_of([] { io::load_mesh(""); }), ErrorCode::kEmptyMesh);
  for (auto f : {io::MeshFormat::kObj, io::MeshFormat::kOff, io::MeshFormat::kPly, io::MeshFormat::kGlb, io::MeshFormat::kGltf}) {
    SCOPED_TRACE(std::string(io::format_name(f)));
    EXPECT_EQ(code_of([&] { io::load_for_morphing("", {.format = f}); }), ErrorCode::kEmptyMesh);
  }
  // NaN position in an OBJ tetrahedron: readable, reported, refused for morphing.
  const std::string nan_obj = "v 1 1 1\nv 1 -1 -1\nv -1 nan -1\nv -1 -1 1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n";
  io::MeshInspection in = io::inspect_mesh(nan_obj);
  EXPECT_TRUE(in.report.has(ErrorCode::kNonFiniteCoordinate));
  EXPECT_FALSE(in.report.usable());
  EXPECT_EQ(code_of([&] { io::load_for_morphing(nan_obj); }), ErrorCode::kNonFiniteCoordinate);
  // ... also with tolerance welding (no grid cell for NaN).
  EXPECT_EQ(code_of([&] { io::load_for_morphing(nan_obj, {.weld = {.weld = true, .tolerance = 1e-6}}); }),
            ErrorCode::kNonFiniteCoordinate);
  EXPECT_EQ(code_of([] { io::load_mesh("\x01\x02garbage"); }), ErrorCode::kUnsupportedFormat);
  EXPECT_EQ(code_of([] { io::load_mesh("v 0 0 0\nf 1 2 3\n"); }), ErrorCode::kIndexOutOfRange);
  EXPECT_EQ(code_of([] { io::load_mesh_file("/nonexistent/mesh.obj"); }), ErrorCode::kIoError);
  EXPECT_EQ(code_of([] { io::load_mesh_file("mesh.stl"); }), ErrorCode::kUnsupportedFormat);
}

TEST(Weld, ToleranceMergesNearVertices) {
  // Two triangles of a square whose shared corners differ by 1e-7: open until welded with tolerance.
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1.0000001 0 0\nv 1 1 0\nv 0 1.0000001 0\nf 1 2 3\nf 4 5 6\n";
  io::MeshInspection exact = io::inspect_mesh(obj);
  EXPECT_EQ(exact.report.components, 2u);
  io::MeshInspection tol = io::inspect_mesh(obj, {.weld = {.weld = true, .tolerance = 1e-6}});
  EXPECT_EQ(tol.report.components, 1u);
  EXPECT_EQ(tol.report.welded_vertices, 2u);
  EXPECT_EQ(tol.report.vertices, 4u);
  EXPECT_EQ(tol.report.edges, 5u);
}

TEST(Cli, InfoPrintsJsonAndExitCodes) {
  CliResult ok = run_cli("info --compact " + shared_data("genus0/small/spot_dec300.obj"));
  ASSERT_EQ(ok.exit_code, 0) << ok.out;
  const auto j = nlohmann::json::parse(ok.out);
  EXPECT_EQ(j["vertices"], 152);
  EXPECT_EQ(j["faces"], 300);
  EXPECT_EQ(j["edges"], 450);
  EXPECT_EQ(j["genus"], 0);
  EXPECT_EQ(j["closed"], true);
  EXPECT_EQ(j["manifold"], true);
  EXPECT_EQ(j["components"], 1);
  EXPECT_EQ(j["welded_vertices"], 0);
  EXPECT_TRUE(j["problems"].empty());
  EXPECT_GT(j["area"].get<double>(), 0.0);
  EXPECT_EQ(j["bbox"]["min"].size(), 3u);

  CliResult duck = run_cli("info " + shared_data("gltf/khronos/Duck.glb"));
  ASSERT_EQ(duck.exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(duck.out)["welded_vertices"], 291);

  CliResult open = run_cli("info " + shared_data("negative/cube_no_bottom.obj"));
  EXPECT_EQ(open.exit_code, 2);
  const auto jo = nlohmann::json::parse(open.out);
  ASSERT_FALSE(jo["problems"].empty());
  EXPECT_EQ(jo["problems"][0]["code"], "open_boundary");

  EXPECT_EQ(run_cli("info /nonexistent.glb").exit_code, 2);
  EXPECT_EQ(run_cli("info").exit_code, 2);
  EXPECT_EQ(run_cli("info --tolerance -1 " + shared_data("genus0/small/cube.obj")).exit_code, 2);
  CliResult help = run_cli("info --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--tolerance"), std::string::npos);
  EXPECT_EQ(run_cli("--help").exit_code, 0);
}
