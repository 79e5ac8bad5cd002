#include "polymorph/features/net_completion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <queue>
#include <set>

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
