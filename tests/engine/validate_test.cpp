// validate() on procedural fixtures with one defect each, and homeomorphic() on real meshes.
#include <gtest/gtest.h>

#include "fixtures.h"
#include "polymorph/io/load.h"
#include "polymorph/mesh/validate.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {

const MeshProblem* find(const MeshReport& r, ErrorCode c) {
  for (const auto& p : r.problems)
    if (p.code == c) return &p;
  return nullptr;
}

io::MeshData two_tetrahedra(bool share_vertex) {
  io::MeshData a = tetrahedron_data();
  const int off = share_vertex ? 3 : 4;
  for (size_t i = share_vertex ? 1 : 0; i < 4; ++i) a.positions.push_back(a.positions[i] + Vec3(3, 0, 0));
  if (share_vertex) a.positions[0] = Vec3(1.5, 0, 0);  // vertex 0 is shared by both tetrahedra
  const size_t nt = a.triangles.size();
  for (size_t f = 0; f < nt; ++f) {
    std::array<int, 3> t = a.triangles[f];
    for (int& v : t) v = (share_vertex && v == 0) ? 0 : v + off;
    a.triangles.push_back(t);
  }
  return a;
}

ErrorCode code_of_first(const MeshReport& r) { return r.problems.empty() ? ErrorCode::kInternal : r.problems[0].code; }

}  // namespace

TEST(Validate, ClosedFixturesAndGenus) {
  MeshReport t = validate(tetrahedron_data());
  EXPECT_TRUE(t.usable());
  EXPECT_EQ(t.vertices, 4u);
  EXPECT_EQ(t.edges, 6u);
  EXPECT_EQ(t.genus, 0);
  EXPECT_TRUE(t.closed && t.manifold && t.oriented);
  MeshReport o = validate(octahedron_data());
  EXPECT_EQ(o.genus, 0);
  EXPECT_NEAR(o.area, 8 * std::sqrt(3.0) / 2, 1e-12);
  EXPECT_EQ(o.bbox_min, Vec3(-1, -1, -1));
  for (int n : {6, 12}) {
    MeshReport r = validate(torus_data(2 * n, n));
    EXPECT_EQ(r.genus, 1);
    EXPECT_EQ(r.euler, 0);
    EXPECT_TRUE(r.usable());
  }
  MeshReport s = validate(mesh_of(sphere_data(3)));  // the SurfaceMesh overload
  EXPECT_EQ(s.genus, 0);
  EXPECT_EQ(s.faces, 8u * 64u);
}

TEST(Validate, OpenBoundaryCountsEdgesAndLoops) {
  io::MeshData d = octahedron_data();
  d.triangles.erase(d.triangles.begin() + 6);  // (3 1 5) and (0 2 4) share no vertex: two holes
  d.triangles.erase(d.triangles.begin() + 0);
  MeshReport r = validate(d);
  EXPECT_FALSE(r.closed);
  EXPECT_EQ(r.boundary_edges, 6u);
  EXPECT_EQ(r.boundary_loops, 2u);
  EXPECT_EQ(r.genus, 0);  // 2C - b - chi = 2 - 2 - (6 - 12 + 6) = 0
  const MeshProblem* p = find(r, ErrorCode::kOpenBoundary);
  ASSERT_NE(p, nullptr);
  EXPECT_NE(p->message.find("6 boundary edges"), std::string::npos) << p->message;
  EXPECT_EQ(p->details["edge"].size(), 2u);
  EXPECT_EQ(code_of_first(r), ErrorCode::kOpenBoundary);
  EXPECT_TRUE(r.manifold);

  // Two holes that touch at a vertex: that vertex is non-manifold.
  io::MeshData bowtie = octahedron_data();
  bowtie.triangles.erase(bowtie.triangles.begin() + 7);  // (0 3 5)
  bowtie.triangles.erase(bowtie.triangles.begin() + 2);  // (1 3 4)
  MeshReport b = validate(bowtie);
  ASSERT_NE(find(b, ErrorCode::kNonManifoldVertex), nullptr);
  EXPECT_EQ(find(b, ErrorCode::kNonManifoldVertex)->details["vertex"], 3);
}

TEST(Validate, MultipleComponents) {
  MeshReport r = validate(two_tetrahedra(false));
  EXPECT_EQ(r.components, 2u);
  EXPECT_TRUE(r.closed);
  EXPECT_EQ(r.genus, 0);  // 2C - b - chi = 4 - 0 - 4
  ASSERT_NE(find(r, ErrorCode::kMultipleComponents), nullptr);
  EXPECT_THROW(r.throw_if_unusable(), Error);
}

TEST(Validate, NonManifoldVertexWhereTwoTetrahedraTouch) {
  MeshReport r = validate(two_tetrahedra(true));
  EXPECT_EQ(r.components, 1u);
  EXPECT_FALSE(r.manifold);
  EXPECT_EQ(r.genus, -1);
  const MeshProblem* p = find(r, ErrorCode::kNonManifoldVertex);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->details["vertex"], 0);
  EXPECT_EQ(p->details["count"], 1);
  EXPECT_EQ(find(r, ErrorCode::kNonManifoldEdge), nullptr);
}

TEST(Validate, NonManifoldEdge) {
  io::MeshData d = tetrahedron_data();
  d.positions.push_back({0, 0, 3});
  d.triangles.push_back({0, 1, 4});  // a fin on edge (0, 1): three faces there
  MeshReport r = validate(d);
  const MeshProblem* p = find(r, ErrorCode::kNonManifoldEdge);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->details["edge"], nlohmann::json::array({0, 1}));
  EXPECT_EQ(p->details["faces"], 3);
  EXPECT_FALSE(r.manifold);
  EXPECT_FALSE(r.closed);
  // The halfedge loader refuses it with the same code.
  try {
    io::load_mesh(std::string("v 1 1 1\nv 1 -1 -1\nv -1 1 -1\nv -1 -1 1\nv 0 0 3\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\nf 1 2 5\n"));
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kNonManifoldEdge);
  }
}

TEST(Validate, FlippedFaceIsInconsistentButOrientable) {
  io::MeshData d = octahedron_data();
  std::swap(d.triangles[3][1], d.triangles[3][2]);
  MeshReport r = validate(d);
  const MeshProblem* p = find(r, ErrorCode::kInconsistentOrientation);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->details["count"], 3);
  EXPECT_TRUE(p->details["orientable"].get<bool>());
  EXPECT_FALSE(r.oriented);
  EXPECT_TRUE(r.orientable);
  EXPECT_EQ(r.genus, 0);
}

TEST(Validate, MoebiusStripIsNotOrientable) {
  // A strip of 6 quads whose ends are glued with a half twist.
  io::MeshData d;
  const int n = 6;
  for (int i = 0; i < n; ++i) {
    const double u = 2 * M_PI * i / n;
    for (int s : {-1, 1}) {
      const double w = 0.3 * s;
      d.positions.emplace_back((1 + w * std::cos(u / 2)) * std::cos(u), (1 + w * std::cos(u / 2)) * std::sin(u), w * std::sin(u / 2));
    }
  }
  for (int i = 0; i < n; ++i) {
    int a = 2 * i, b = 2 * i + 1;
    int c = 2 * ((i + 1) % n), e = 2 * ((i + 1) % n) + 1;
    if (i == n - 1) std::swap(c, e);  // the twist
    d.triangles.push_back({a, c, e});
    d.triangles.push_back({a, e, b});
  }
  MeshReport r = validate(d);
  EXPECT_FALSE(r.orientable);
  EXPECT_EQ(r.boundary_loops, 1u);
  EXPECT_EQ(r.genus, -1);
  const MeshProblem* p = find(r, ErrorCode::kInconsistentOrientation);
  ASSERT_NE(p, nullptr);
  EXPECT_NE(p->message.find("not orientable"), std::string::npos);
}

TEST(Validate, DegenerateNaNOutOfRangeEmpty) {
  io::MeshData d = tetrahedron_data();
  d.triangles.push_back({0, 0, 1});
  MeshReport rep = validate(d);
  ASSERT_NE(find(rep, ErrorCode::kDegenerateFace), nullptr);
  EXPECT_EQ(find(rep, ErrorCode::kDegenerateFace)->details["face"], 4);

  io::MeshData flat;  // a closed "pillow" whose two triangles are collinear: zero area
  flat.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.triangles = {{0, 1, 2}, {0, 2, 1}};
  MeshReport rf = validate(flat);
  ASSERT_NE(find(rf, ErrorCode::kDegenerateFace), nullptr);
  EXPECT_EQ(find(rf, ErrorCode::kDegenerateFace)->details["zero_area_faces"], 2);

  io::MeshData nan = tetrahedron_data();
  nan.positions[3].z() = std::numeric_limits<double>::infinity();
  MeshReport rn = validate(nan);
  ASSERT_NE(find(rn, ErrorCode::kNonFiniteCoordinate), nullptr);
  EXPECT_EQ(find(rn, ErrorCode::kNonFiniteCoordinate)->details["vertex"], 3);
  EXPECT_TRUE(rn.bbox_min.allFinite());

  io::MeshData oor = tetrahedron_data();
  oor.triangles.push_back({0, 1, 17});
  MeshReport ro = validate(oor);
  ASSERT_FALSE(ro.problems.empty());
  EXPECT_EQ(ro.problems[0].code, ErrorCode::kIndexOutOfRange);
  EXPECT_EQ(ro.problems[0].details["face"], 4);

  MeshReport re = validate(io::MeshData{});
  ASSERT_EQ(re.problems.size(), 1u);
  EXPECT_EQ(re.problems[0].code, ErrorCode::kEmptyMesh);
  EXPECT_EQ(re.to_json()["genus"], nullptr);
}

TEST(Validate, ReportJsonHasTheInfoFields) {
  const auto j = validate(torus_data(8, 4)).to_json();
  for (const char* k : {"vertices", "faces", "edges", "genus", "closed", "manifold", "components", "area", "bbox",
                        "welded_vertices", "problems"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["genus"], 1);
  EXPECT_EQ(j["edges"], 96);
}

TEST(Homeomorphic, RealPairs) {
  auto load = [](const char* f) { return validate(io::load_for_morphing_file(shared_data(f)).mesh); };
  const MeshReport spot = load("genus0/small/spot_dec300.obj"), blub = load("genus0/small/blub_dec300.obj");
  const MeshReport bob = load("genus1/small/bob_dec300.obj"), torus = load("genus1/small/torus_16x8.obj");
  EXPECT_TRUE(homeomorphic(spot, blub).ok);
  EXPECT_TRUE(homeomorphic(bob, torus).ok);
  HomeomorphismCheck h = homeomorphic(spot, bob);
  EXPECT_FALSE(h.ok);
  EXPECT_NE(h.reason.find("genus 0"), std::string::npos) << h.reason;
  EXPECT_NE(h.reason.find("genus 1"), std::string::npos) << h.reason;
  const MeshReport open = io::inspect_mesh_file(shared_data("negative/cube_no_bottom.obj")).report;
  HomeomorphismCheck o = homeomorphic(spot, open);
  EXPECT_FALSE(o.ok);
  EXPECT_NE(o.reason.find("B is open"), std::string::npos) << o.reason;
  EXPECT_TRUE(homeomorphic(mesh_of(sphere_data(1)), mesh_of(octahedron_data())).ok);
  EXPECT_FALSE(homeomorphic(mesh_of(sphere_data(1)), mesh_of(torus_data(8, 4))).ok);
}
