#include <gtest/gtest.h>

#include <set>

#include "fixtures.h"
#include "polymorph/io/load.h"
#include "polymorph/mesh/surface_mesh.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {
long euler(const SurfaceMesh& m) {
  return static_cast<long>(m.n_vertices()) - static_cast<long>(m.n_edges()) + static_cast<long>(m.n_faces());
}
}  // namespace

TEST(SurfaceMesh, TetrahedronConnectivity) {
  SurfaceMesh m = mesh_of(tetrahedron_data());
  EXPECT_EQ(m.n_vertices(), 4u);
  EXPECT_EQ(m.n_edges(), 6u);
  EXPECT_EQ(m.n_faces(), 4u);
  EXPECT_NO_THROW(m.check_integrity());
  for (int v = 0; v < 4; ++v) EXPECT_EQ(m.valence(Vertex(v)), 3u);
  EXPECT_EQ(euler(m), 2);
}

TEST(SurfaceMesh, OutgoingIsCounterClockwise) {
  SurfaceMesh m = mesh_of(octahedron_data());
  // Around +z (vertex 4) seen from outside (+z looking down), CCW order is +x, +y, -x, -y.
  auto nb = m.neighbors(Vertex(4));
  ASSERT_EQ(nb.size(), 4u);
  std::vector<int> ids;
  for (auto v : nb) ids.push_back(v.idx());
  auto start = std::find(ids.begin(), ids.end(), 0) - ids.begin();
  std::vector<int> rotated;
  for (size_t k = 0; k < 4; ++k) rotated.push_back(ids[(static_cast<size_t>(start) + k) % 4]);
  EXPECT_EQ(rotated, (std::vector<int>{0, 2, 1, 3}));
  const auto out = m.outgoing(Vertex(4));
  for (size_t k = 0; k < out.size(); ++k) {
    EXPECT_EQ(m.ccw_rotated(out[k]), out[(k + 1) % out.size()]);
    EXPECT_EQ(m.cw_rotated(out[(k + 1) % out.size()]), out[k]);
  }
}

TEST(SurfaceMesh, SplitEdgeKeepsClosedManifoldAndArea) {
  SurfaceMesh m = mesh_of(sphere_data(1));
  const double area = m.surface_area();
  const size_t nv = m.n_vertices(), nf = m.n_faces();
  for (int i = 0; i < 10; ++i) {
    Vertex v = m.split_edge(Edge(i * 3), 0.3);
    EXPECT_EQ(m.valence(v), 4u);
    EXPECT_NO_THROW(m.check_integrity());
  }
  EXPECT_EQ(m.n_vertices(), nv + 10);
  EXPECT_EQ(m.n_faces(), nf + 20);
  EXPECT_EQ(euler(m), 2);
  EXPECT_LT(rel_diff(m.surface_area(), area), 1e-12);
}

TEST(SurfaceMesh, SplitFaceKeepsClosedManifoldAndArea) {
  SurfaceMesh m = mesh_of(octahedron_data());
  const double area = m.surface_area();
  Vertex v = m.split_face(Face(2), Vec3(0.2, 0.3, 0.5));
  EXPECT_EQ(m.valence(v), 3u);
  EXPECT_NO_THROW(m.check_integrity());
  EXPECT_EQ(m.n_faces(), 10u);
  EXPECT_EQ(euler(m), 2);
  EXPECT_LT(rel_diff(m.surface_area(), area), 1e-12);
}

TEST(SurfaceMesh, SplitBoundaryEdge) {
  io::MeshData d;
  d.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  d.triangles = {{0, 1, 2}, {1, 3, 2}};
  SurfaceMesh m = mesh_of(d);
  Vertex v = m.split_edge(m.find_edge(Vertex(0), Vertex(1)), 0.5);
  EXPECT_NO_THROW(m.check_integrity());
  EXPECT_TRUE(m.is_boundary(v));
  EXPECT_EQ(m.n_faces(), 3u);
  Vertex w = m.split_edge(m.find_edge(Vertex(1), Vertex(2)), 0.5);
  EXPECT_NO_THROW(m.check_integrity());
  EXPECT_FALSE(m.is_boundary(w));
  EXPECT_NEAR(m.surface_area(), 1.0, 1e-12);
}

TEST(SurfaceMesh, PropertiesFollowGrowth) {
  SurfaceMesh m = mesh_of(octahedron_data());
  auto vp = m.add_vertex_property<int>("v:tag", 7);
  auto fp = m.add_face_property<double>("f:w", 1.5);
  m.split_edge(Edge(0), 0.5);
  EXPECT_EQ(vp.vector().size(), m.n_vertices());
  EXPECT_EQ(vp[Vertex(6)], 7);
  EXPECT_EQ(fp.vector().size(), m.n_faces());
  SurfaceMesh copy = m;
  auto cp = copy.get_vertex_property<int>("v:tag");
  ASSERT_TRUE(cp.is_valid());
  cp[Vertex(0)] = 3;
  EXPECT_EQ(vp[Vertex(0)], 7);
}

TEST(SurfaceMesh, CornerUvsInterpolatedOnSplit) {
  io::MeshData d = octahedron_data();
  for (size_t f = 0; f < d.triangles.size(); ++f)
    for (int k = 0; k < 3; ++k) d.corner_uvs.push_back(Vec2(d.positions[static_cast<size_t>(d.triangles[f][k])].x(), d.positions[static_cast<size_t>(d.triangles[f][k])].y()));
  SurfaceMesh m = io::to_surface_mesh(d);
  ASSERT_TRUE(m.has_corner_uvs());
  Vertex v = m.split_edge(Edge(3), 0.25);
  Vertex w = m.split_face(Face(5), Vec3(0.2, 0.5, 0.3));
  for (Vertex x : {v, w})
    for (Halfedge h : m.outgoing(x)) {
      Halfedge in = m.opposite(h);
      if (m.is_boundary(in)) continue;
      const Vec2 uv = m.corner_uvs()[static_cast<size_t>(in.idx())];
      EXPECT_NEAR(uv.x(), m.position(x).x(), 1e-12);
      EXPECT_NEAR(uv.y(), m.position(x).y(), 1e-12);
    }
  // all corners still agree with positions
  for (size_t h = 0; h < m.n_halfedges(); ++h) {
    Halfedge hh(static_cast<int>(h));
    if (m.is_boundary(hh)) continue;
    EXPECT_NEAR(m.corner_uvs()[h].x(), m.position(m.to_vertex(hh)).x(), 1e-12);
  }
}

TEST(SurfaceMesh, RejectsNonManifoldEdge) {
  io::MeshData d = tetrahedron_data();
  d.triangles.push_back({0, 1, 2});
  try {
    mesh_of(d);
    FAIL();
  } catch (const Error& e) {
    EXPECT_TRUE(e.code() == ErrorCode::kNonManifoldEdge || e.code() == ErrorCode::kInconsistentOrientation);
  }
}

TEST(SurfaceMesh, RejectsFlippedFace) {
  io::MeshData d = tetrahedron_data();
  std::swap(d.triangles[1][1], d.triangles[1][2]);
  try {
    mesh_of(d);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInconsistentOrientation);
  }
}

TEST(SurfaceMesh, LoadsSharedObjAndWelds) {
  auto lm = io::load_mesh_file(shared_data("genus0/small/spot_dec300.obj"));
  EXPECT_EQ(lm.mesh.n_vertices(), 152u);
  EXPECT_EQ(lm.mesh.n_faces(), 300u);
  EXPECT_EQ(euler(lm.mesh), 2);
  EXPECT_NO_THROW(lm.mesh.check_integrity());
}
