#include "net_completion_shared.h"

#include <limits>
#include <map>
#include <queue>
#include <set>

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boyer_myrvold_planar_test.hpp>
#include <boost/graph/planar_face_traversal.hpp>

#include "polymorph/features/net_completion.h"

namespace polymorph::features {

namespace completion_detail {

/// True when `tris` is a closed oriented 2-manifold triangulation on `n` vertices of Euler
/// characteristic 2 - 2 genus, without repeated edges between the same two vertices beyond the
/// two triangles sharing it. Fills `why` otherwise.
bool is_closed_triangulation(const std::vector<Tri>& tris, int n, int genus, std::string* why) {
  std::map<Pair, int> directed;
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k) {
      Pair d{t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]};
      if (++directed[d] > 1) {
        if (why) *why = "chain " + std::to_string(d[0]) + "-" + std::to_string(d[1]) + " is used twice in the same direction";
        return false;
      }
    }
  std::set<Pair> edges;
  for (const auto& [d, c] : directed) {
    if (!directed.count(Pair{d[1], d[0]})) {
      if (why) *why = "chain " + std::to_string(d[0]) + "-" + std::to_string(d[1]) + " borders only one patch";
      return false;
    }
    edges.insert(undirected(d[0], d[1]));
  }
  std::vector<int> used(static_cast<size_t>(n), 0);
  for (const auto& t : tris)
    for (int v : t) used[static_cast<size_t>(v)] = 1;
  for (int v = 0; v < n; ++v)
    if (!used[static_cast<size_t>(v)]) {
      if (why) *why = "feature " + std::to_string(v) + " is on no patch";
      return false;
    }
  // Each vertex link must be one cycle (manifold).
  for (int v = 0; v < n; ++v) {
    std::map<int, int> next;  // around v: for triangle (v, a, b): a -> b
    for (const auto& t : tris)
      for (int k = 0; k < 3; ++k)
        if (t[static_cast<size_t>(k)] == v) next[t[static_cast<size_t>((k + 1) % 3)]] = t[static_cast<size_t>((k + 2) % 3)];
    if (next.empty()) continue;
    int start = next.begin()->first, cur = start;
    size_t steps = 0;
    do {
      auto it = next.find(cur);
      if (it == next.end()) break;
      cur = it->second;
      ++steps;
    } while (cur != start && steps <= next.size());
    if (steps != next.size() || cur != start) {
      if (why) *why = "feature " + std::to_string(v) + " has patches that do not close into one fan";
      return false;
    }
  }
  const long chi = static_cast<long>(n) - static_cast<long>(edges.size()) + static_cast<long>(tris.size());
  if (chi != 2 - 2 * genus) {
    if (why) *why = "the patches have Euler characteristic " + std::to_string(chi) + ", not " + std::to_string(2 - 2 * genus);
    return false;
  }
  return true;
}

namespace {

using PlanarGraph = boost::adjacency_list<boost::vecS, boost::vecS, boost::undirectedS,
                                          boost::property<boost::vertex_index_t, int>,
                                          boost::property<boost::edge_index_t, int>>;

PlanarGraph make_graph(int n, const std::vector<Pair>& edges) {
  PlanarGraph g(static_cast<size_t>(n));
  for (const auto& e : edges) boost::add_edge(static_cast<size_t>(e[0]), static_cast<size_t>(e[1]), g);
  int i = 0;
  boost::graph_traits<PlanarGraph>::edge_iterator ei, ee;
  for (boost::tie(ei, ee) = boost::edges(g); ei != ee; ++ei) boost::put(boost::edge_index, g, *ei, i++);
  return g;
}

struct FaceCollector : public boost::planar_face_traversal_visitor {
  std::vector<std::vector<int>> faces;
  void begin_face() { faces.emplace_back(); }
  template <class V>
  void next_vertex(V v) { faces.back().push_back(static_cast<int>(v)); }
};

}  // namespace

bool planar(int n, const std::vector<Pair>& edges) {
  PlanarGraph g = make_graph(n, edges);
  return boost::boyer_myrvold_planarity_test(g);
}

/// Faces of a planar graph's embedding (each a vertex cycle; orientation is Boost's).
std::vector<std::vector<int>> planar_faces(int n, const std::vector<Pair>& edges) {
  PlanarGraph g = make_graph(n, edges);
  using Embedding = std::vector<std::vector<boost::graph_traits<PlanarGraph>::edge_descriptor>>;
  Embedding emb(static_cast<size_t>(n));
  boost::boyer_myrvold_planarity_test(boost::boyer_myrvold_params::graph = g,
                                      boost::boyer_myrvold_params::embedding = &emb[0]);
  FaceCollector fc;
  boost::planar_face_traversal(g, &emb[0], fc);
  return fc.faces;
}

}  // namespace completion_detail

namespace {

using completion_detail::Pair;
using completion_detail::Tri;
using completion_detail::undirected;

/// Rotates a triangle so its smallest index comes first (keeps orientation).
Tri canonical(Tri t) {
  while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
  return t;
}

std::vector<Tri> dedupe(const std::vector<Tri>& in) {
  std::set<Tri> seen;
  std::vector<Tri> out;
  for (const auto& t : in) {
    Tri c = canonical(t);
    if (seen.insert(c).second) out.push_back(c);
  }
  return out;
}

}  // namespace

VoronoiDiagram geodesic_voronoi(const SurfaceMesh& mesh, const std::vector<Vertex>& sources) {
  const size_t nv = mesh.n_vertices();
  VoronoiDiagram vd;
  vd.region.assign(nv, -1);
  vd.dist.assign(nv, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (size_t i = 0; i < sources.size(); ++i) {
    const size_t v = static_cast<size_t>(sources[i].idx());
    POLYMORPH_CHECK(v < nv, "source vertex out of range");
    vd.dist[v] = 0;
    vd.region[v] = static_cast<int>(i);
    queue.push({0.0, static_cast<int>(v)});
  }
  while (!queue.empty()) {
    auto [d, vi] = queue.top();
    queue.pop();
    const Vertex v(vi);
    if (d > vd.dist[static_cast<size_t>(vi)]) continue;
    for (Halfedge h : mesh.outgoing(v)) {
      const Vertex w = mesh.to_vertex(h);
      const double nd = d + (mesh.position(w) - mesh.position(v)).norm();
      const size_t wi = static_cast<size_t>(w.idx());
      if (nd < vd.dist[wi] || (nd == vd.dist[wi] && vd.region[static_cast<size_t>(vi)] < vd.region[wi])) {
        vd.dist[wi] = nd;
        vd.region[wi] = vd.region[static_cast<size_t>(vi)];
        queue.push({nd, w.idx()});
      }
    }
  }
  std::map<Pair, double> best;
  for (size_t e = 0; e < mesh.n_edges(); ++e) {
    const Halfedge h = SurfaceMesh::halfedge(Edge(static_cast<int>(e)), 0);
    const size_t u = static_cast<size_t>(mesh.from_vertex(h).idx()), w = static_cast<size_t>(mesh.to_vertex(h).idx());
    const int ru = vd.region[u], rw = vd.region[w];
    if (ru < 0 || rw < 0 || ru == rw) continue;
    const double len = vd.dist[u] + mesh.edge_length(Edge(static_cast<int>(e))) + vd.dist[w];
    auto key = undirected(ru, rw);
    auto it = best.find(key);
    if (it == best.end() || len < it->second) best[key] = len;
  }
  for (const auto& [k, len] : best) {
    vd.adjacent.push_back(k);
    vd.adjacent_length.push_back(len);
  }
  std::vector<Tri> tris;
  for (size_t f = 0; f < mesh.n_faces(); ++f) {
    auto vs = mesh.vertices(Face(static_cast<int>(f)));
    Tri t{vd.region[static_cast<size_t>(vs[0].idx())], vd.region[static_cast<size_t>(vs[1].idx())],
          vd.region[static_cast<size_t>(vs[2].idx())]};
    if (t[0] >= 0 && t[1] >= 0 && t[2] >= 0 && t[0] != t[1] && t[1] != t[2] && t[0] != t[2]) tris.push_back(t);
  }
  vd.triangles = dedupe(tris);
  return vd;
}

}  // namespace polymorph::features
