#include "polymorph/features/net_completion.h"

#include "polymorph/features/path_finder.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <queue>
#include <set>
#include <unordered_map>

#include <memory>
#include <numeric>

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boyer_myrvold_planar_test.hpp>
#include <boost/graph/planar_face_traversal.hpp>


namespace polymorph::features {

namespace {

using Tri = std::array<int, 3>;
using Pair = std::array<int, 2>;

Pair undirected(int i, int j) { return i < j ? Pair{i, j} : Pair{j, i}; }

/// Rotates a triangle so its smallest index comes first (keeps orientation).
Tri canonical(Tri t) {
  while (t[0] > t[1] || t[0] > t[2]) t = {t[1], t[2], t[0]};
  return t;
}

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

std::vector<Tri> dedupe(const std::vector<Tri>& in) {
  std::set<Tri> seen;
  std::vector<Tri> out;
  for (const auto& t : in) {
    Tri c = canonical(t);
    if (seen.insert(c).second) out.push_back(c);
  }
  return out;
}

/// Boundary loops of a set of oriented triangles: sequences of vertices around each hole, in the
/// direction a filling triangle would take (reverse of the existing triangles' boundary edges).
/// Returns false when a hole is not a simple loop.
bool hole_loops(const std::vector<Tri>& tris, std::vector<std::vector<int>>* loops) {
  std::set<Pair> directed;
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k) directed.insert({t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]});
  // Missing directed edges: reverse of a boundary edge. Hole edge b->a for boundary a->b.
  std::map<int, std::vector<int>> out;
  size_t count = 0;
  for (const auto& d : directed)
    if (!directed.count({d[1], d[0]})) {
      out[d[1]].push_back(d[0]);
      ++count;
    }
  std::set<Pair> used;
  for (auto& [v, targets] : out) {
    for (int w : targets) {
      if (used.count({v, w})) continue;
      std::vector<int> loop{v};
      int cur = v, nxt = w;
      used.insert({cur, nxt});
      size_t guard = 0;
      while (nxt != v && guard++ <= count) {
        loop.push_back(nxt);
        auto it = out.find(nxt);
        if (it == out.end() || it->second.size() != 1) return false;  // pinched hole
        cur = nxt;
        nxt = it->second[0];
        used.insert({cur, nxt});
      }
      if (nxt != v) return false;
      loops->push_back(loop);
    }
  }
  return true;
}


/// Removes triangles that cannot belong to one closed triangulation: any triangle sharing a
/// directed chain with another, then at every feature whose triangles form several fans, all
/// fans but the largest. What remains has only simple holes.
std::vector<Tri> drop_conflicts(std::vector<Tri> tris) {
  for (int round = 0; round < 16; ++round) {
    std::map<Pair, int> directed;
    for (const auto& t : tris)
      for (int k = 0; k < 3; ++k) ++directed[{t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]}];
    std::vector<Tri> kept;
    for (const auto& t : tris) {
      bool bad = false;
      for (int k = 0; k < 3; ++k) bad |= directed[{t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]}] > 1;
      if (!bad) kept.push_back(t);
    }
    bool changed = kept.size() != tris.size();
    tris = std::move(kept);
    // fans around each vertex: for triangle (v, a, b), a -> b around v
    std::map<int, std::vector<size_t>> around;
    for (size_t i = 0; i < tris.size(); ++i)
      for (int v : tris[i]) around[v].push_back(i);
    std::set<size_t> drop;
    for (const auto& [v, ids] : around) {
      std::map<int, size_t> by_first;  // a -> triangle id
      std::map<int, int> next;
      for (size_t id : ids) {
        const Tri& t = tris[id];
        int k = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
        const int a = t[static_cast<size_t>((k + 1) % 3)], b = t[static_cast<size_t>((k + 2) % 3)];
        by_first[a] = id;
        next[a] = b;
      }
      // group into fans by following next; start at entries with no predecessor, then cycles
      std::set<int> has_pred;
      for (const auto& [a, b] : next) has_pred.insert(b);
      std::vector<std::vector<size_t>> fans;
      std::set<int> seen;
      auto walk = [&](int start) {
        std::vector<size_t> fan;
        int cur = start;
        while (next.count(cur) && !seen.count(cur)) {
          seen.insert(cur);
          fan.push_back(by_first[cur]);
          cur = next[cur];
        }
        fans.push_back(fan);
      };
      for (const auto& [a, b] : next)
        if (!has_pred.count(a)) walk(a);
      for (const auto& [a, b] : next)
        if (!seen.count(a)) walk(a);
      if (fans.size() <= 1) continue;
      size_t largest = 0;
      for (size_t f = 1; f < fans.size(); ++f)
        if (fans[f].size() > fans[largest].size()) largest = f;
      for (size_t f = 0; f < fans.size(); ++f)
        if (f != largest) drop.insert(fans[f].begin(), fans[f].end());
    }
    if (!drop.empty()) {
      std::vector<Tri> rest;
      for (size_t i = 0; i < tris.size(); ++i)
        if (!drop.count(i)) rest.push_back(tris[i]);
      tris = std::move(rest);
      changed = true;
    }
    if (!changed) break;
  }
  return tris;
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

namespace {

/// Minimum-cost triangulation of a hole loop by dynamic programming over its diagonals.
/// `cost(i, j)` is the price of a new chain between features i and j (infinite = forbidden).
template <class CostFn, class TriCostFn>
bool triangulate_hole(const std::vector<int>& loop, CostFn cost, TriCostFn tri_cost, std::vector<Tri>* out) {
  const size_t n = loop.size();
  if (n < 3) return false;
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<std::vector<double>> best(n, std::vector<double>(n, inf));
  std::vector<std::vector<size_t>> split(n, std::vector<size_t>(n, 0));
  for (size_t i = 0; i + 1 < n; ++i) best[i][i + 1] = 0;
  for (size_t len = 2; len < n; ++len)
    for (size_t i = 0; i + len < n; ++i) {
      const size_t j = i + len;
      // the chord (i, j) is a new chain unless it is the loop's closing edge (0, n-1)
      const double chord = (i == 0 && j == n - 1) ? 0.0 : cost(loop[i], loop[j]);
      if (!std::isfinite(chord)) continue;
      for (size_t k = i + 1; k < j; ++k) {
        const double c = best[i][k] + best[k][j] + chord + tri_cost(loop[i], loop[k], loop[j]);
        if (c < best[i][j]) {
          best[i][j] = c;
          split[i][j] = k;
        }
      }
    }
  if (!std::isfinite(best[0][n - 1])) return false;
  std::vector<std::pair<size_t, size_t>> stack{{0, n - 1}};
  while (!stack.empty()) {
    auto [i, j] = stack.back();
    stack.pop_back();
    if (j - i < 2) continue;
    const size_t k = split[i][j];
    out->push_back({loop[i], loop[k], loop[j]});
    stack.push_back({i, k});
    stack.push_back({k, j});
  }
  return true;
}

}  // namespace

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

bool planar(int n, const std::vector<Pair>& edges) {
  PlanarGraph g = make_graph(n, edges);
  return boost::boyer_myrvold_planarity_test(g);
}

struct FaceCollector : public boost::planar_face_traversal_visitor {
  std::vector<std::vector<int>> faces;
  void begin_face() { faces.emplace_back(); }
  template <class V>
  void next_vertex(V v) { faces.back().push_back(static_cast<int>(v)); }
};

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

}  // namespace

CompletedNet complete_net(const SurfaceMesh& a, const std::vector<Vertex>& fa, const SurfaceMesh& b,
                          const std::vector<Vertex>& fb, int genus, const CompletionOptions& opt) {
  const int n = static_cast<int>(fa.size());
  POLYMORPH_CHECK(fa.size() == fb.size(), "feature lists differ in length");
  const int minimum = genus == 0 ? 3 : (genus == 1 ? 7 : 4 * genus + 2);
  if (genus > 1)
    throw Error(ErrorCode::kInvalidFeatures, "net completion supports genus 0 and 1, the meshes have genus " + std::to_string(genus));
  if (n < minimum)
    throw Error(ErrorCode::kInvalidFeatures,
                "net completion needs at least " + std::to_string(minimum) + " features on a genus-" +
                    std::to_string(genus) + " surface, got " + std::to_string(n),
                {{"features", n}, {"minimum", minimum}});
  for (const auto& c : opt.existing)
    if (c[0] < 0 || c[0] >= n || c[1] < 0 || c[1] >= n || c[0] == c[1])
      throw Error(ErrorCode::kInvalidFeatures, "existing chain (" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ") is not a pair of distinct features");

  const VoronoiDiagram va = geodesic_voronoi(a, fa);
  const VoronoiDiagram vb = geodesic_voronoi(b, fb);
  std::map<Pair, double> len_a, len_b;
  for (size_t i = 0; i < va.adjacent.size(); ++i) len_a[va.adjacent[i]] = va.adjacent_length[i];
  for (size_t i = 0; i < vb.adjacent.size(); ++i) len_b[vb.adjacent[i]] = vb.adjacent_length[i];
  auto euclid = [&](const SurfaceMesh& m, const std::vector<Vertex>& f, int i, int j) {
    return (m.position(f[static_cast<size_t>(i)]) - m.position(f[static_cast<size_t>(j)])).norm();
  };
  // Combined length of a chain: Voronoi path lengths where the regions touch, otherwise a
  // straight-line estimate made dearer so that touching pairs are preferred.
  auto combined = [&](int i, int j) {
    const Pair k = undirected(i, j);
    auto ia = len_a.find(k), ib = len_b.find(k);
    const double la = ia != len_a.end() ? ia->second : 2.0 * euclid(a, fa, i, j);
    const double lb = ib != len_b.end() ? ib->second : 2.0 * euclid(b, fb, i, j);
    return la + lb;
  };
  // Slivers: penalise triangles with a small angle at a feature (measured on both meshes).
  auto min_angle = [&](const SurfaceMesh& m, const std::vector<Vertex>& f, int i, int j, int k) {
    const Vec3 p[3] = {m.position(f[static_cast<size_t>(i)]), m.position(f[static_cast<size_t>(j)]), m.position(f[static_cast<size_t>(k)])};
    double best = M_PI;
    for (int c = 0; c < 3; ++c) {
      const Vec3 u = p[(c + 1) % 3] - p[c], w = p[(c + 2) % 3] - p[c];
      const double nu = u.norm(), nw = w.norm();
      if (nu == 0 || nw == 0) return 0.0;
      best = std::min(best, std::acos(std::clamp(u.dot(w) / (nu * nw), -1.0, 1.0)));
    }
    return best;
  };
  double scale = 0;
  for (const auto& [k, l] : len_a) scale = std::max(scale, l);
  for (const auto& [k, l] : len_b) scale = std::max(scale, l);
  auto tri_cost = [&](int i, int j, int k) {
    const double ang = std::min(min_angle(a, fa, i, j, k), min_angle(b, fb, i, j, k));
    const double sliver = 10.0 * M_PI / 180.0;
    return ang < sliver ? scale * (sliver - ang) / sliver : 0.0;
  };

  std::set<Pair> forbidden;
  for (const auto& f : opt.forbidden) forbidden.insert(undirected(f[0], f[1]));
  auto allowed = [&](const Tri& t) {
    for (int k = 0; k < 3; ++k)
      if (forbidden.count(undirected(t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]))) return false;
    return true;
  };
  std::set<Tri> tb;
  for (const auto& t : vb.triangles)
    if (allowed(t)) tb.insert(t);
  std::vector<Tri> common;
  std::vector<Tri> only_a, only_b(tb.begin(), tb.end());
  for (const auto& t : va.triangles)
    if (allowed(t)) {
      only_a.push_back(t);
      if (tb.count(t)) common.push_back(t);
    }

  auto attempt = [&](std::vector<Tri> tris, std::string* why) -> std::vector<Tri> {
    tris = drop_conflicts(std::move(tris));
    std::set<Pair> edges;
    for (const auto& t : tris)
      for (int k = 0; k < 3; ++k) edges.insert(undirected(t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]));
    std::vector<std::vector<int>> loops;
    if (!hole_loops(tris, &loops)) {
      *why = "the Voronoi diagrams of A and B leave a pinched hole";
      return {};
    }
    if (tris.empty()) {
      *why = "the Voronoi diagrams of A and B share no triangle";
      return {};
    }
    for (const auto& loop : loops) {
      std::vector<Tri> fill;
      auto cost = [&](int i, int j) {
        return edges.count(undirected(i, j)) || forbidden.count(undirected(i, j)) ? std::numeric_limits<double>::infinity()
                                                                                  : combined(i, j);
      };
      if (!triangulate_hole(loop, cost, tri_cost, &fill)) {
        *why = "a hole of " + std::to_string(loop.size()) + " features cannot be triangulated without repeating a chain";
        return {};
      }
      for (const auto& t : fill) {
        tris.push_back(t);
        for (int k = 0; k < 3; ++k) edges.insert(undirected(t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]));
      }
    }
    if (!is_closed_triangulation(tris, n, genus, why)) return {};
    return tris;
  };

  std::string why_common, why_a, why_b;
  std::vector<Tri> result = attempt(common, &why_common);
  if (result.empty()) result = attempt(only_a, &why_a);
  if (result.empty()) result = attempt(only_b, &why_b);
  if (result.empty() && genus == 0) {
    // Fallback: a maximal planar graph grown greedily from the chains that are Voronoi-dual on
    // both meshes, then on one, then any pair, shortest combined length first. On a sphere every
    // embedding of a planar graph can be realised with the features where they are, so the
    // consistent router can route it; the Voronoi-dual chains keep it short.
    std::vector<std::pair<std::pair<int, double>, Pair>> cand;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const Pair k{i, j};
        const int tier = (len_a.count(k) && len_b.count(k)) ? 0 : (len_a.count(k) || len_b.count(k)) ? 1 : 2;
        cand.push_back({{tier, combined(i, j)}, k});
      }
    std::sort(cand.begin(), cand.end());
    std::vector<Pair> edges;
    for (const auto& c : opt.existing) edges.push_back(undirected(c[0], c[1]));
    if (!planar(n, edges))
      throw Error(ErrorCode::kInvalidFeatures, "the drawn chains do not form a planar net on a genus-0 surface");
    const size_t target = static_cast<size_t>(3 * n - 6);
    for (const auto& [key, e] : cand) {
      if (edges.size() >= target) break;
      if (std::find(edges.begin(), edges.end(), e) != edges.end() || forbidden.count(e)) continue;
      edges.push_back(e);
      if (!planar(n, edges)) edges.pop_back();
    }
    std::vector<Tri> tris;
    for (const auto& f : planar_faces(n, edges))
      if (f.size() == 3) tris.push_back({f[0], f[1], f[2]});
    if (edges.size() == target && tris.size() == static_cast<size_t>(2 * n - 4)) {
      // Orient the faces consistently: Boost's traversal order may be clockwise; make the
      // triangulation's orientation agree with A's geometry using the first face's normal.
      std::string why;
      if (!is_closed_triangulation(tris, n, genus, &why))
        for (auto& t : tris) std::swap(t[1], t[2]);
      if (is_closed_triangulation(tris, n, genus, &why)) {
        const Tri& t = tris.front();
        const Vec3 p0 = a.position(fa[static_cast<size_t>(t[0])]), p1 = a.position(fa[static_cast<size_t>(t[1])]),
                   p2 = a.position(fa[static_cast<size_t>(t[2])]);
        Vec3 centroid = Vec3::Zero();
        for (const auto& v : fa) centroid += a.position(v);
        centroid /= static_cast<double>(n);
        if ((p1 - p0).cross(p2 - p0).dot((p0 + p1 + p2) / 3.0 - centroid) < 0)
          for (auto& tt : tris) std::swap(tt[1], tt[2]);
        result = tris;
      }
    }
  }
  if (result.empty())
    throw Error(ErrorCode::kInvalidFeatures,
                "cannot complete the net: the " + std::to_string(n) +
                    " features do not cut the surface into triangular patches (" + why_common + "; A alone: " +
                    why_a + "; B alone: " + why_b + ")" +
                    (genus > 0 ? "; on a torus the features must spread around the handle in both directions" : ""),
                {{"features", n}, {"reason", why_common}});

  CompletedNet out;
  std::set<Pair> have;
  for (const auto& c : opt.existing) {
    if (have.insert(undirected(c[0], c[1])).second) {
      out.chains.push_back(c);
      out.added.push_back(false);
    }
  }
  std::set<Pair> tri_edges;
  for (const auto& t : result)
    for (int k = 0; k < 3; ++k) tri_edges.insert(undirected(t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]));
  for (const auto& c : opt.existing)
    if (!tri_edges.count(undirected(c[0], c[1])))
      throw Error(ErrorCode::kInvalidFeatures,
                  "cannot complete the net around the drawn chain " + std::to_string(c[0]) + "-" + std::to_string(c[1]) +
                      ": it crosses the triangulation the features give; remove it or add features near it",
                  {{"chain", c}});
  // Added chains in order of combined length (shortest first), as the router prefers.
  std::vector<std::pair<double, Pair>> add;
  for (const auto& e : tri_edges)
    if (!have.count(e)) add.push_back({combined(e[0], e[1]), e});
  std::sort(add.begin(), add.end());
  for (const auto& [l, e] : add) {
    out.chains.push_back(e);
    out.added.push_back(true);
    const Pair k = undirected(e[0], e[1]);
    out.length_a += len_a.count(k) ? len_a[k] : euclid(a, fa, e[0], e[1]);
    out.length_b += len_b.count(k) ? len_b[k] : euclid(b, fb, e[0], e[1]);
  }
  out.triangles = result;
  return out;
}


// ------------------------------------------------------------------ genus 1: cut the handle first

std::vector<std::array<int, 2>> torus_cocycle(const SurfaceMesh& m) {
  const size_t nv = m.n_vertices(), nf = m.n_faces(), ne = m.n_edges();
  POLYMORPH_CHECK(nv > 0 && nf > 0, "torus_cocycle of an empty mesh");
  std::vector<char> in_tree(ne, 0), seen(nv, 0);
  std::vector<int> queue{0};
  seen[0] = 1;
  for (size_t q = 0; q < queue.size(); ++q)
    for (Halfedge h : m.outgoing(Vertex(queue[q]))) {
      const size_t w = static_cast<size_t>(m.to_vertex(h).idx());
      if (seen[w]) continue;
      seen[w] = 1;
      in_tree[static_cast<size_t>(SurfaceMesh::edge(h).idx())] = 1;
      queue.push_back(static_cast<int>(w));
    }
  // Dual spanning tree over the edges not in the tree; fvia[g] is the halfedge of the parent
  // face that crosses into g.
  std::vector<int> fparent(nf, -1), fdepth(nf, 0);
  std::vector<Halfedge> fvia(nf);
  std::vector<char> fseen(nf, 0), in_cotree(ne, 0);
  std::vector<int> fqueue{0};
  fseen[0] = 1;
  for (size_t q = 0; q < fqueue.size(); ++q)
    for (Halfedge h : m.halfedges(Face(fqueue[q]))) {
      const size_t e = static_cast<size_t>(SurfaceMesh::edge(h).idx());
      if (in_tree[e]) continue;
      const Face g = m.face(SurfaceMesh::opposite(h));
      if (!g.is_valid() || fseen[static_cast<size_t>(g.idx())]) continue;
      const size_t gi = static_cast<size_t>(g.idx());
      fseen[gi] = 1;
      fparent[gi] = fqueue[q];
      fdepth[gi] = fdepth[static_cast<size_t>(fqueue[q])] + 1;
      fvia[gi] = h;
      in_cotree[e] = 1;
      fqueue.push_back(g.idx());
    }
  std::vector<std::array<int, 2>> w(ne, {0, 0});
  auto add = [&](Halfedge h, int k) {  // the dual cycle crosses from face(h) into face(opposite(h))
    w[static_cast<size_t>(SurfaceMesh::edge(h).idx())][static_cast<size_t>(k)] += (h.idx() & 1) ? -1 : 1;
  };
  int k = 0;
  for (size_t e = 0; e < ne; ++e) {
    if (in_tree[e] || in_cotree[e]) continue;
    POLYMORPH_CHECK(k < 2, "torus_cocycle: the mesh has more than two generators (genus > 1)");
    const Halfedge h = SurfaceMesh::halfedge(Edge(static_cast<int>(e)), 0);
    add(h, k);
    int x = m.face(SurfaceMesh::opposite(h)).idx(), y = m.face(h).idx();
    while (x != y) {
      if (fdepth[static_cast<size_t>(x)] >= fdepth[static_cast<size_t>(y)]) {
        add(SurfaceMesh::opposite(fvia[static_cast<size_t>(x)]), k);
        x = fparent[static_cast<size_t>(x)];
      } else {
        add(fvia[static_cast<size_t>(y)], k);
        y = fparent[static_cast<size_t>(y)];
      }
    }
    ++k;
  }
  POLYMORPH_CHECK(k == 2, "torus_cocycle: the mesh is not a torus (" + std::to_string(k) + " generators)");
  return w;
}

namespace {

using Cls = std::array<int, 2>;

Cls cls_of(const std::vector<Cls>& w, Halfedge h) {
  const Cls& c = w[static_cast<size_t>(SurfaceMesh::edge(h).idx())];
  return (h.idx() & 1) ? Cls{-c[0], -c[1]} : c;
}
Cls operator+(Cls a, Cls b) { return {a[0] + b[0], a[1] + b[1]}; }
Cls operator-(Cls a, Cls b) { return {a[0] - b[0], a[1] - b[1]}; }
Cls operator-(Cls a) { return {-a[0], -a[1]}; }
int det(Cls a, Cls b) { return a[0] * b[1] - a[1] * b[0]; }
bool primitive(Cls a) { return std::gcd(std::abs(a[0]), std::abs(a[1])) == 1; }

/// Voronoi neighbours of the features on one mesh, with the homology class of each dual path
/// (feature i -> boundary edge -> feature j): per unordered pair (i < j), class -> length.
std::map<Pair, std::map<Cls, double>> dual_paths(const SurfaceMesh& mesh, const std::vector<Vertex>& sources,
                                                 const std::vector<Cls>& w) {
  const size_t nv = mesh.n_vertices();
  std::vector<int> region(nv, -1);
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  std::vector<Cls> pot(nv, Cls{0, 0});
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  for (size_t i = 0; i < sources.size(); ++i) {
    const size_t v = static_cast<size_t>(sources[i].idx());
    dist[v] = 0;
    region[v] = static_cast<int>(i);
    queue.push({0.0, static_cast<int>(v)});
  }
  while (!queue.empty()) {
    const auto [d, vi] = queue.top();
    queue.pop();
    if (d > dist[static_cast<size_t>(vi)]) continue;
    for (Halfedge h : mesh.outgoing(Vertex(vi))) {
      const size_t wi = static_cast<size_t>(mesh.to_vertex(h).idx());
      const double nd = d + mesh.edge_length(SurfaceMesh::edge(h));
      if (nd < dist[wi]) {
        dist[wi] = nd;
        region[wi] = region[static_cast<size_t>(vi)];
        pot[wi] = pot[static_cast<size_t>(vi)] + cls_of(w, h);
        queue.push({nd, static_cast<int>(wi)});
      }
    }
  }
  std::map<Pair, std::map<Cls, double>> out;
  for (size_t hi = 0; hi < mesh.n_halfedges(); ++hi) {
    const Halfedge h(static_cast<int>(hi));
    const size_t u = static_cast<size_t>(mesh.from_vertex(h).idx()), v = static_cast<size_t>(mesh.to_vertex(h).idx());
    if (region[u] < 0 || region[v] < 0 || region[u] >= region[v]) continue;
    const Cls c = pot[u] + cls_of(w, h) - pot[v];
    const double len = dist[u] + mesh.edge_length(SurfaceMesh::edge(h)) + dist[v];
    auto& slot = out[{region[u], region[v]}];
    auto it = slot.find(c);
    if (it == slot.end() || len < it->second) slot[c] = len;
  }
  return out;
}

struct HEdge {
  int to;
  Cls ca, cb;
  double len;
};

/// Shortest simple cycle of at least three chains through `base` in the feature graph whose
/// classes on A and on B satisfy `ok`, avoiding the features in `avoid`. Empty when none.
struct Step {
  int node;
  Cls ca, cb;  // classes of the chain from the previous node (or the base) to this one
};

template <class Ok>
std::vector<Step> shortest_cycle(const std::vector<std::vector<HEdge>>& adj, int base, const std::vector<char>& avoid, Ok ok) {
  constexpr int kR = 3, kW = 2 * kR + 1;
  auto in_range = [&](Cls c) { return std::abs(c[0]) <= kR && std::abs(c[1]) <= kR; };
  auto key = [&](int node, Cls a, Cls b, int steps) {
    long k = node;
    for (int x : {a[0], a[1], b[0], b[1]}) k = k * kW + (x + kR);
    return k * 4 + steps;
  };
  struct St {
    int node;
    Cls a, b;
    int steps;
  };
  std::unordered_map<long, double> dist;
  std::unordered_map<long, std::pair<long, HEdge>> parent;  // key -> (parent key, edge taken)
  using Item = std::pair<double, long>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  std::unordered_map<long, St> state;
  const St s0{base, {0, 0}, {0, 0}, 0};
  const long k0 = key(base, s0.a, s0.b, 0);
  dist[k0] = 0;
  state[k0] = s0;
  open.push({0.0, k0});
  int hits = 0;
  while (!open.empty() && hits < 64) {
    const auto [d, k] = open.top();
    open.pop();
    if (d > dist[k]) continue;
    const St s = state[k];
    if (s.node == base && k != k0) {
      if (s.steps >= 3 && ok(s.a, s.b)) {
        ++hits;
        std::vector<Step> walk;  // steps into base, ..., first feature after base
        for (long x = k; x != k0; x = parent[x].first) walk.push_back({state[x].node, parent[x].second.ca, parent[x].second.cb});
        std::reverse(walk.begin(), walk.end());  // first feature ... base
        std::set<int> uniq;
        for (const Step& st : walk) uniq.insert(st.node);
        if (uniq.size() == walk.size()) {
          std::rotate(walk.rbegin(), walk.rbegin() + 1, walk.rend());  // base first
          return walk;
        }
      }
      continue;  // a walk never passes through the base
    }
    for (const HEdge& e : adj[static_cast<size_t>(s.node)]) {
      if (e.to != base && avoid[static_cast<size_t>(e.to)]) continue;
      const St t{e.to, s.a + e.ca, s.b + e.cb, std::min(3, s.steps + 1)};
      if (!in_range(t.a) || !in_range(t.b)) continue;
      const long kt = key(t.node, t.a, t.b, t.steps);
      const double nd = d + e.len;
      auto it = dist.find(kt);
      if (it != dist.end() && it->second <= nd) continue;
      dist[kt] = nd;
      state[kt] = t;
      parent[kt] = {k, e};
      open.push({nd, kt});
    }
  }
  return {};
}

/// Sector of every outgoing halfedge of every feature: the dart of the net edge just clockwise
/// before it (-1 at a feature on no chain).
std::vector<std::map<int, int>> sector_keys(const MeshNet& net) {
  const SurfaceMesh& m = net.mesh();
  std::vector<std::map<int, int>> out(net.features().size());
  for (size_t i = 0; i < net.features().size(); ++i) {
    const Vertex v = net.features()[i];
    const auto outs = m.outgoing(v);
    const size_t n = outs.size();
    std::vector<int> dart(n, -1);
    for (size_t k = 0; k < n; ++k) {
      const int c = net.edge_chain(SurfaceMesh::edge(outs[k]));
      if (c >= 0) dart[k] = dart_of(c, net.features()[static_cast<size_t>(net.chain_ends(c).first)] != v);
    }
    int last = -1;
    for (size_t k = 0; k < n; ++k)
      if (dart[k] >= 0) last = dart[k];  // the last net edge wraps round to the first slots
    for (size_t k = 0; k < n; ++k) {
      if (dart[k] >= 0) {
        last = dart[k];
        continue;
      }
      out[i][outs[k].idx()] = last;
    }
  }
  return out;
}

/// Distances through free vertices from one corner (feature, sector) to every node.
std::vector<double> corner_distances(const MeshNet& net, const std::vector<std::map<int, int>>& keys,
                                     const std::map<std::pair<int, int>, int>& node_of, int feature, int key, size_t n_nodes) {
  const SurfaceMesh& m = net.mesh();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> out(n_nodes, inf), dist(m.n_vertices(), inf);
  std::map<int, int> feature_at;
  for (size_t i = 0; i < net.features().size(); ++i) feature_at[net.features()[i].idx()] = static_cast<int>(i);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;
  const Vertex src = net.features()[static_cast<size_t>(feature)];
  for (Halfedge h : m.outgoing(src)) {
    const Vertex w = m.to_vertex(h);
    if (net.vertex_mark(w) != -1) continue;
    auto it = keys[static_cast<size_t>(feature)].find(h.idx());
    if (it == keys[static_cast<size_t>(feature)].end() || it->second != key) continue;
    const double d = m.edge_length(SurfaceMesh::edge(h));
    if (d < dist[static_cast<size_t>(w.idx())]) {
      dist[static_cast<size_t>(w.idx())] = d;
      open.push({d, w.idx()});
    }
  }
  while (!open.empty()) {
    const auto [d, vi] = open.top();
    open.pop();
    if (d > dist[static_cast<size_t>(vi)]) continue;
    for (Halfedge h : m.outgoing(Vertex(vi))) {
      const Vertex y = m.to_vertex(h);
      const double nd = d + m.edge_length(SurfaceMesh::edge(h));
      const int mark = net.vertex_mark(y);
      if (mark == -1) {
        if (nd < dist[static_cast<size_t>(y.idx())]) {
          dist[static_cast<size_t>(y.idx())] = nd;
          open.push({nd, y.idx()});
        }
      } else if (mark == -2) {
        const int f = feature_at[y.idx()];
        const Halfedge back = SurfaceMesh::opposite(h);
        auto kit = keys[static_cast<size_t>(f)].find(back.idx());
        if (kit == keys[static_cast<size_t>(f)].end()) continue;
        auto nit = node_of.find({f, kit->second});
        if (nit != node_of.end()) out[static_cast<size_t>(nit->second)] = std::min(out[static_cast<size_t>(nit->second)], nd);
      }
    }
  }
  return out;
}

/// Corners of the disk the embedded loop chains cut, walking its boundary with the disk on the
/// left from the base's first loop chain: (feature, dart just clockwise before the corner).
std::vector<std::pair<int, int>> disk_corners(const MeshNet& net) {
  std::vector<std::pair<int, int>> out;
  const int d0 = dart_of(0, false);
  int d = d0;
  const size_t limit = 4 * net.n_chains() + 4;
  do {
    const int c = dart_chain(d);
    const auto [from, to] = net.chain_ends(c);
    const int u = dart_reversed(d) ? from : to;
    const int r = d ^ 1;
    const auto rot = net.rotation_at(u);
    const auto it = std::find(rot.begin(), rot.end(), r);
    POLYMORPH_CHECK(it != rot.end(), "loop dart missing from the rotation");
    const size_t pos = static_cast<size_t>(it - rot.begin());
    const int prev = rot[(pos + rot.size() - 1) % rot.size()];
    out.push_back({u, prev});
    d = prev;
  } while (d != d0 && out.size() <= limit);
  return out;
}

struct LoopAttempt {
  std::vector<int> alpha, beta;
};

}  // namespace

TorusNet complete_torus_net(const SurfaceMesh& a, const std::vector<Vertex>& fa, const SurfaceMesh& b,
                            const std::vector<Vertex>& fb, const CompletionOptions& opt) {
  const int n = static_cast<int>(fa.size());
  POLYMORPH_CHECK(fa.size() == fb.size(), "feature lists differ in length");
  if (n < 7)
    throw Error(ErrorCode::kInvalidFeatures,
                "net completion needs at least 7 features on a genus-1 surface, got " + std::to_string(n),
                {{"features", n}, {"minimum", 7}});
  if (!opt.existing.empty())
    throw Error(ErrorCode::kInvalidFeatures, "cutting the handle first needs a net without drawn chains");
  std::set<Pair> forbidden;
  for (const auto& f : opt.forbidden) forbidden.insert(undirected(f[0], f[1]));
  const std::vector<Cls> wa = torus_cocycle(a), wb = torus_cocycle(b);
  const auto pa = dual_paths(a, fa, wa), pb = dual_paths(b, fb, wb);
  // Feature graph: pairs that are Voronoi neighbours on both meshes, each way they touch.
  std::vector<std::vector<HEdge>> adj(static_cast<size_t>(n));
  // Pairs that touch on one mesh only join with the class and length of their shortest path on
  // the other, at a higher price.
  const PathFinder finder_a(a), finder_b(b);
  auto shortest = [](const SurfaceMesh& m, const PathFinder& pf, const std::vector<Cls>& w, Vertex s, Vertex t) {
    const PathResult r = pf.shortest_path(s.idx(), t.idx());
    std::map<Cls, double> out;
    if (!r.found()) return out;
    Cls c{0, 0};
    for (size_t k = 0; k + 1 < r.vertices.size(); ++k) c = c + cls_of(w, m.find_halfedge(r.vertices[k], r.vertices[k + 1]));
    out[c] = r.length;
    return out;
  };
  std::set<Pair> pairs;
  for (const auto& [pr, c] : pa) pairs.insert(pr);
  for (const auto& [pr, c] : pb) pairs.insert(pr);
  for (const Pair& pr : pairs) {
    if (forbidden.count(pr)) continue;
    auto ia = pa.find(pr);
    auto ib = pb.find(pr);
    const bool both = ia != pa.end() && ib != pb.end();
    const std::map<Cls, double> ca = ia != pa.end() ? ia->second : shortest(a, finder_a, wa, fa[static_cast<size_t>(pr[0])], fa[static_cast<size_t>(pr[1])]);
    const std::map<Cls, double> cb = ib != pb.end() ? ib->second : shortest(b, finder_b, wb, fb[static_cast<size_t>(pr[0])], fb[static_cast<size_t>(pr[1])]);
    for (const auto& [cla, la] : ca)
      for (const auto& [clb, lb] : cb) {
        const double len = (la + lb) * (both ? 1.0 : 1.5);
        adj[static_cast<size_t>(pr[0])].push_back({pr[1], cla, clb, len});
        adj[static_cast<size_t>(pr[1])].push_back({pr[0], -cla, -clb, len});
      }
  }
  // The reason from the attempt that got furthest (stage: 1 no second loop, 2 loops not
  // embeddable alike, 3 cut disk not triangulable, 4 triangulation against the loops).
  std::string why = "no feature has a loop of chains around the handle on both meshes";
  int why_stage = 0;
  auto note = [&](int stage, std::string text) {
    if (stage > why_stage) why_stage = stage, why = std::move(text);
  };
  for (int base = 0; base < n; ++base) {
    std::vector<char> avoid(static_cast<size_t>(n), 0);
    const std::vector<Step> alpha_steps = shortest_cycle(adj, base, avoid, [](Cls x, Cls y) {
      return x != Cls{0, 0} && y != Cls{0, 0} && primitive(x) && primitive(y);
    });
    if (alpha_steps.empty()) continue;
    std::vector<int> alpha;
    for (const Step& st : alpha_steps) alpha.push_back(st.node);
    Cls alpha_a{0, 0}, alpha_b{0, 0};
    for (const Step& st : alpha_steps) alpha_a = alpha_a + st.ca, alpha_b = alpha_b + st.cb;
    for (int f : alpha) avoid[static_cast<size_t>(f)] = 1;
    const std::vector<Step> beta_steps = shortest_cycle(adj, base, avoid, [&](Cls x, Cls y) {
      return std::abs(det(x, alpha_a)) == 1 && std::abs(det(y, alpha_b)) == 1;
    });
    std::vector<int> beta;
    for (const Step& st : beta_steps) beta.push_back(st.node);
    // Class each loop chain must have on A and on B: the one of the dual path it follows.
    std::vector<Cls> want[2];
    for (const auto* steps : {&alpha_steps, &beta_steps})
      for (size_t k = 0; k < steps->size(); ++k) {
        const Step& next = (*steps)[(k + 1) % steps->size()];
        want[0].push_back(next.ca);
        want[1].push_back(next.cb);
      }
    if (beta.empty()) {
      note(1, "the features on the loop round the handle through feature " + std::to_string(base) +
                  " leave no second loop that crosses it once on both meshes");
      continue;
    }
    // Embed both loops on scratch nets.
    std::vector<std::pair<int, int>> ends;
    for (const auto* loop : {&alpha, &beta})
      for (size_t k = 0; k < loop->size(); ++k) ends.emplace_back((*loop)[k], (*loop)[(k + 1) % loop->size()]);
    const int na = static_cast<int>(alpha.size()), nb = static_cast<int>(beta.size());
    const int alpha_out = dart_of(0, false), alpha_in = dart_of(na - 1, true);
    const int beta_out = dart_of(na, false), beta_in = dart_of(na + nb - 1, true);
    std::unique_ptr<MeshNet> nets[2];
    bool placed = false;
    std::string loop_text;
    for (int f : alpha) loop_text += (loop_text.empty() ? "" : "-") + std::to_string(f);
    loop_text += " and ";
    for (size_t k = 0; k < beta.size(); ++k) loop_text += (k ? "-" : "") + std::to_string(beta[k]);
    for (int choice = 0; choice < 2 && !placed; ++choice) {
      nets[0] = std::make_unique<MeshNet>(a, fa, ends, "A", wa);
      nets[1] = std::make_unique<MeshNet>(b, fb, ends, "B", wb);
      Rotation target(static_cast<size_t>(n));
      for (int c = 0; c < na + nb; ++c) {
        target[static_cast<size_t>(ends[static_cast<size_t>(c)].first)].push_back(dart_of(c, false));
        target[static_cast<size_t>(ends[static_cast<size_t>(c)].second)].push_back(dart_of(c, true));
      }
      target[static_cast<size_t>(base)] = choice == 0 ? std::vector<int>{alpha_out, beta_out, alpha_in, beta_in}
                                                      : std::vector<int>{alpha_out, beta_in, alpha_in, beta_out};
      bool ok = true;
      for (int s = 0; s < 2 && ok; ++s)
        for (int c = 0; c < na + nb && ok; ++c)
          ok = nets[s]->route(c, &target, true) && nets[s]->path_class(c) == want[s][static_cast<size_t>(c)];
      if (!ok) continue;
      const auto ca = disk_corners(*nets[0]), cb = disk_corners(*nets[1]);
      bool same = ca.size() == static_cast<size_t>(2 * (na + nb)) && ca.size() == cb.size();
      for (size_t k = 0; same && k < ca.size(); ++k) same = ca[k].first == cb[k].first;
      placed = same;
    }
    if (!placed) {
      note(2, "the loops " + loop_text + " (through feature " + std::to_string(base) +
                  ") cannot be embedded crossing once, each chain round the handle the way its Voronoi neighbours touch, on both meshes");
      continue;
    }
    // Nodes: the disk's corners, then the features inside it.
    const auto corners = disk_corners(*nets[0]);
    const auto corners_b = disk_corners(*nets[1]);
    const size_t m = corners.size();
    std::vector<int> label;
    std::map<std::pair<int, int>, int> node_of[2];
    for (size_t k = 0; k < m; ++k) {
      label.push_back(corners[k].first);
      node_of[0][corners[k]] = static_cast<int>(k);
      node_of[1][corners_b[k]] = static_cast<int>(k);
    }
    std::vector<char> on_loop(static_cast<size_t>(n), 0);
    for (int f : alpha) on_loop[static_cast<size_t>(f)] = 1;
    for (int f : beta) on_loop[static_cast<size_t>(f)] = 1;
    for (int f = 0; f < n; ++f)
      if (!on_loop[static_cast<size_t>(f)]) {
        node_of[0][{f, -1}] = static_cast<int>(label.size());
        node_of[1][{f, -1}] = static_cast<int>(label.size());
        label.push_back(f);
      }
    const size_t nn = label.size(), inf_node = nn;
    std::vector<std::vector<double>> cost(nn, std::vector<double>(nn, 0.0));
    for (int s = 0; s < 2; ++s) {
      const auto keys = sector_keys(*nets[s]);
      for (const auto& [corner, node] : node_of[s]) {
        const auto d = corner_distances(*nets[s], keys, node_of[s], corner.first, corner.second, nn);
        for (size_t y = 0; y < nn; ++y) cost[static_cast<size_t>(node)][y] += 0.5 * d[y];
      }
    }
    std::set<Pair> used;
    std::vector<Pair> edges;
    for (size_t k = 0; k < m; ++k) {
      edges.push_back({static_cast<int>(k), static_cast<int>((k + 1) % m)});
      edges.push_back({static_cast<int>(k), static_cast<int>(inf_node)});
      used.insert(undirected(label[k], label[(k + 1) % m]));
    }
    std::vector<std::pair<double, Pair>> cand;
    for (size_t x = 0; x < nn; ++x)
      for (size_t y = x + 1; y < nn; ++y) {
        const double c = cost[x][y] + cost[y][x];
        if (label[x] == label[y] || !std::isfinite(c)) continue;
        cand.push_back({c, {static_cast<int>(x), static_cast<int>(y)}});
      }
    std::sort(cand.begin(), cand.end());
    const size_t total = 3 * (nn + 1) - 6;
    const int nodes = static_cast<int>(nn + 1);
    std::vector<Pair> added;
    for (const auto& [c, e] : cand) {
      if (edges.size() >= total) break;
      const Pair lp = undirected(label[static_cast<size_t>(e[0])], label[static_cast<size_t>(e[1])]);
      if (used.count(lp) || forbidden.count(lp)) continue;
      edges.push_back(e);
      if (!planar(nodes, edges)) {
        edges.pop_back();
        continue;
      }
      used.insert(lp);
      added.push_back(e);
    }
    if (edges.size() != total) {
      note(3, "the disk cut by the loops " + loop_text + " cannot be triangulated without joining two features twice");
      continue;
    }
    auto faces = planar_faces(nodes, edges);
    // Orient: the patch beside the first boundary side runs corner 0 -> corner 1.
    bool flip = false;
    for (const auto& f : faces) {
      if (f.size() != 3 || std::find(f.begin(), f.end(), static_cast<int>(inf_node)) != f.end()) continue;
      for (int k = 0; k < 3; ++k) {
        if (f[static_cast<size_t>(k)] == 0 && f[static_cast<size_t>((k + 1) % 3)] == 1) flip = false;
        if (f[static_cast<size_t>(k)] == 1 && f[static_cast<size_t>((k + 1) % 3)] == 0) flip = true;
      }
    }
    std::vector<Tri> tris;
    for (const auto& f : faces) {
      if (f.size() != 3 || std::find(f.begin(), f.end(), static_cast<int>(inf_node)) != f.end()) continue;
      Tri t{label[static_cast<size_t>(f[0])], label[static_cast<size_t>(f[1])], label[static_cast<size_t>(f[2])]};
      if (flip) std::swap(t[1], t[2]);
      tris.push_back(t);
    }
    std::string bad;
    if (!is_closed_triangulation(tris, n, 1, &bad)) {
      note(3, "the triangulation of the disk cut by the loops " + loop_text + " does not close: " + bad);
      continue;
    }
    TorusNet out;
    out.loop_a = alpha;
    out.loop_b = beta;
    std::map<Pair, int> chain_of;
    for (size_t c = 0; c < ends.size(); ++c) {
      out.chains.push_back({ends[c].first, ends[c].second});
      chain_of[undirected(ends[c].first, ends[c].second)] = static_cast<int>(c);
    }
    out.n_loop_chains = ends.size();
    std::sort(added.begin(), added.end(), [&](const Pair& x, const Pair& y) {
      return cost[static_cast<size_t>(x[0])][static_cast<size_t>(x[1])] < cost[static_cast<size_t>(y[0])][static_cast<size_t>(y[1])];
    });
    for (const Pair& e : added) {
      const int i = label[static_cast<size_t>(e[0])], j = label[static_cast<size_t>(e[1])];
      chain_of[undirected(i, j)] = static_cast<int>(out.chains.size());
      out.chains.push_back({i, j});
    }
    out.rotation.assign(static_cast<size_t>(n), {});
    for (int v = 0; v < n; ++v) {
      std::map<int, int> next;
      for (const Tri& t : tris)
        for (int k = 0; k < 3; ++k)
          if (t[static_cast<size_t>(k)] == v) next[t[static_cast<size_t>((k + 1) % 3)]] = t[static_cast<size_t>((k + 2) % 3)];
      int cur = next.begin()->first;
      for (size_t s = 0; s < next.size(); ++s) {
        const int c = chain_of.at(undirected(v, cur));
        out.rotation[static_cast<size_t>(v)].push_back(dart_of(c, out.chains[static_cast<size_t>(c)][0] != v));
        cur = next[cur];
      }
    }
    // The loops as embedded must run round each feature in the order the triangulation gives.
    bool agrees = true;
    for (int s = 0; s < 2; ++s)
      for (int v = 0; v < n && agrees; ++v) {
        const auto emb = nets[s]->rotation_at(v);
        std::vector<int> sub;
        for (int d : out.rotation[static_cast<size_t>(v)])
          if (std::find(emb.begin(), emb.end(), d) != emb.end()) sub.push_back(d);
        agrees = same_cyclic_order(sub, emb);
      }
    if (!agrees) {
      note(4, "the triangulation of the disk cut by the loops " + loop_text + " disagrees with their embedding");
      continue;
    }
    for (size_t c = 0; c < ends.size(); ++c) {
      out.loop_path_a.push_back(nets[0]->path(static_cast<int>(c)));
      out.loop_path_b.push_back(nets[1]->path(static_cast<int>(c)));
    }
    out.triangles = tris;
    out.fa = nets[0]->features();
    out.fb = nets[1]->features();
    out.mesh_a = nets[0]->release_mesh();
    out.mesh_b = nets[1]->release_mesh();
    return out;
  }
  throw Error(ErrorCode::kInvalidFeatures,
              "cannot cut the handle through the " + std::to_string(n) + " features: " + why +
                  "; spread the features around the handle in both directions, or add features",
              {{"features", n}, {"reason", why}});
}

FeatureSpec complete_feature_spec(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                                  const std::vector<std::array<int, 2>>& forbidden, CompletedNet* report) {
  const std::vector<Vertex> fa = resolve_features(spec, a, 'a');
  const std::vector<Vertex> fb = resolve_features(spec, b, 'b');
  const long chi_a = static_cast<long>(a.n_vertices()) - static_cast<long>(a.n_edges()) + static_cast<long>(a.n_faces());
  const long chi_b = static_cast<long>(b.n_vertices()) - static_cast<long>(b.n_edges()) + static_cast<long>(b.n_faces());
  if (chi_a != chi_b)
    throw Error(ErrorCode::kNotHomeomorphic,
                "the meshes have different genus (" + std::to_string((2 - chi_a) / 2) + " and " +
                    std::to_string((2 - chi_b) / 2) + ")");
  CompletionOptions opt;
  for (const auto& c : spec.chains) opt.existing.push_back({c.from, c.to});
  opt.forbidden = forbidden;
  CompletedNet net = complete_net(a, fa, b, fb, static_cast<int>((2 - chi_a) / 2), opt);
  FeatureSpec out = spec;
  out.options.complete_net = false;
  int k = 0;
  for (size_t i = 0; i < net.chains.size(); ++i)
    if (net.added[i]) out.chains.push_back({net.chains[i][0], net.chains[i][1], "added[" + std::to_string(k++) + "]"});
  if (report) *report = std::move(net);
  return out;
}

}  // namespace polymorph::features
