// Shortest paths, chain routing on one mesh, net graph embedding.

#include <gtest/gtest.h>

#include <set>

#include "fixtures.h"
#include "polymorph/features/net_graph.h"
#include "polymorph/features/path_finder.h"
#include "polymorph/features/routing.h"
#include "polymorph/io/load.h"

using namespace polymorph;

namespace {

void expect_valid_path(const SurfaceMesh& m, const std::vector<Vertex>& p, double length) {
  double len = 0;
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    ASSERT_TRUE(m.find_edge(p[k], p[k + 1]).is_valid()) << "step " << k << " is not an edge";
    len += (m.position(p[k + 1]) - m.position(p[k])).norm();
  }
  EXPECT_NEAR(len, length, 1e-9 * std::max(1.0, len));
}

/// Plain Dijkstra over all vertices, for comparison.
double dijkstra_length(const SurfaceMesh& m, int s, int t) {
  std::vector<double> d(m.n_vertices(), 1e300);
  std::set<std::pair<double, int>> q;
  d[static_cast<size_t>(s)] = 0;
  q.insert({0, s});
  while (!q.empty()) {
    auto [dv, v] = *q.begin();
    q.erase(q.begin());
    if (v == t) return dv;
    for (Vertex w : m.neighbors(Vertex(v))) {
      const double nd = dv + (m.position(w) - m.position(Vertex(v))).norm();
      if (nd < d[static_cast<size_t>(w.idx())]) {
        q.erase({d[static_cast<size_t>(w.idx())], w.idx()});
        d[static_cast<size_t>(w.idx())] = nd;
        q.insert({nd, w.idx()});
      }
    }
  }
  return -1;
}

}  // namespace

TEST(PathFinder, MatchesDijkstraOnRealMesh) {
  const auto lm = io::load_mesh_file(test::shared_data("genus0/small/spot_low_resolution.obj"));
  const PathFinder pf(lm.mesh);
  const int n = static_cast<int>(lm.mesh.n_vertices());
  for (int k = 0; k < 20; ++k) {
    const int s = (k * 7919) % n, t = (k * 104729 + 13) % n;
    const PathResult r = pf.shortest_path(s, t);
    ASSERT_TRUE(r.found());
    EXPECT_EQ(r.vertices.front().idx(), s);
    EXPECT_EQ(r.vertices.back().idx(), t);
    expect_valid_path(lm.mesh, r.vertices, r.length);
    EXPECT_NEAR(r.length, dijkstra_length(lm.mesh, s, t), 1e-9);
  }
}

TEST(PathFinder, BlockedVerticesAndErrors) {
  const SurfaceMesh m = test::mesh_of(test::octahedron_data());
  const PathFinder pf(m);
  // +x to -x: two edges through one of the four equator vertices; block all but -z.
  std::vector<std::uint8_t> blocked(6, 0);
  blocked[2] = blocked[3] = blocked[4] = 1;
  const PathResult r = pf.shortest_path(0, 1, &blocked);
  ASSERT_EQ(r.vertices.size(), 3u);
  EXPECT_EQ(r.vertices[1].idx(), 5);
  blocked[5] = 1;
  EXPECT_FALSE(pf.shortest_path(0, 1, &blocked).found());
  EXPECT_THROW(pf.shortest_path(0, 6), Error);
  try {
    pf.shortest_path(-1, 2);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kIndexOutOfRange);
  }
}

TEST(MeshNet, ChainsNeverTouchAndChordsAreSplit) {
  const SurfaceMesh m = test::mesh_of(test::sphere_data(2));
  // Octahedron vertices 0..5 are the features; the 12 octahedron edges are the chains.
  std::vector<std::pair<int, int>> ends = {{0, 2}, {0, 3}, {0, 4}, {0, 5}, {1, 2}, {1, 3},
                                           {1, 4}, {1, 5}, {2, 4}, {2, 5}, {3, 4}, {3, 5}};
  MeshNet net(m, {Vertex(0), Vertex(1), Vertex(2), Vertex(3), Vertex(4), Vertex(5)}, ends, "A");
  for (int c = 0; c < 12; ++c) ASSERT_TRUE(net.route(c, nullptr)) << "chain " << c;
  net.mesh().check_integrity();
  std::vector<int> owner(net.mesh().n_vertices(), -1);
  for (int c = 0; c < 12; ++c) {
    const auto& p = net.path(c);
    expect_valid_path(net.mesh(), p, net.path_length(c));
    for (size_t k = 1; k + 1 < p.size(); ++k) {
      EXPECT_EQ(owner[static_cast<size_t>(p[k].idx())], -1) << "chains share vertex " << p[k].idx();
      owner[static_cast<size_t>(p[k].idx())] = c;
    }
  }
  // No edge outside the net joins two net vertices.
  for (size_t e = 0; e < net.mesh().n_edges(); ++e) {
    const Halfedge h = SurfaceMesh::halfedge(Edge(static_cast<int>(e)), 0);
    if (net.edge_chain(Edge(static_cast<int>(e))) >= 0) continue;
    EXPECT_FALSE(net.vertex_mark(net.mesh().from_vertex(h)) != -1 && net.vertex_mark(net.mesh().to_vertex(h)) != -1)
        << "chord at edge " << e;
  }
  // Every feature has 4 chains; the rotation lists them.
  for (int f = 0; f < 6; ++f) EXPECT_EQ(net.rotation_at(f).size(), 4u);
}

TEST(MeshNet, SectorConstraintFollowsTheTarget) {
  // On the octahedron net around +z (feature 4), CCW seen from outside: +x, +y, -x, -y.
  const SurfaceMesh m = test::mesh_of(test::sphere_data(3));
  std::vector<std::pair<int, int>> ends = {{4, 0}, {4, 2}, {4, 1}, {4, 3}};
  MeshNet net(m, {Vertex(0), Vertex(1), Vertex(2), Vertex(3), Vertex(4)}, ends, "A");
  // Target at feature 4 deliberately twisted: chain to -x (2) between +x (0) and +y (1)... i.e.
  // order 0, 2, 1, 3 instead of the geometric 0, 1, 2, 3.
  Rotation target(5);
  target[4] = {dart_of(0, false), dart_of(2, false), dart_of(1, false), dart_of(3, false)};
  for (int f = 0; f < 4; ++f) target[static_cast<size_t>(f)] = {dart_of(f, true)};
  for (int c : {0, 1, 3, 2}) ASSERT_TRUE(net.route(c, &target)) << c;
  EXPECT_TRUE(same_cyclic_order(net.rotation_at(4), target[4]));
}

TEST(NetGraph, OctahedronEmbeddingAndFaces) {
  NetGraph g;
  g.n_features = 6;
  g.chains = {{0, 2}, {0, 3}, {0, 4}, {0, 5}, {1, 2}, {1, 3}, {1, 4}, {1, 5}, {2, 4}, {2, 5}, {3, 4}, {3, 5}};
  EXPECT_TRUE(g.is_three_connected());
  auto rot = g.planar_rotation();
  ASSERT_TRUE(rot.has_value());
  EXPECT_EQ(g.faces(*rot).size(), 8u);
  EXPECT_EQ(g.faces(mirrored(*rot)).size(), 8u);
  for (const auto& f : g.faces(*rot)) EXPECT_EQ(f.size(), 3u);
  // K5 is not planar; a 4-cycle is not 3-connected.
  NetGraph k5;
  k5.n_features = 5;
  for (int i = 0; i < 5; ++i)
    for (int j = i + 1; j < 5; ++j) k5.chains.emplace_back(i, j);
  EXPECT_FALSE(k5.planar_rotation().has_value());
  NetGraph c4;
  c4.n_features = 4;
  c4.chains = {{0, 1}, {1, 2}, {2, 3}, {3, 0}};
  EXPECT_FALSE(c4.is_three_connected());
  int n = 0;
  c4.components(&n);
  EXPECT_EQ(n, 1);
}
