// Net completion on a sphere (genus 0): the triangles the geodesic Voronoi diagrams of both
// meshes agree on, holes filled by least combined length, else a greedy maximal planar graph.
// Genus 1 is in torus_completion.cpp; the shared pieces in net_completion_shared.cpp.

#include "polymorph/features/net_completion.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>

#include "net_completion_shared.h"

namespace polymorph::features {

namespace {

using completion_detail::is_closed_triangulation;
using completion_detail::Pair;
using completion_detail::planar;
using completion_detail::planar_faces;
using completion_detail::Tri;
using completion_detail::undirected;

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

double euclid(const SurfaceMesh& m, const std::vector<Vertex>& f, int i, int j) {
  return (m.position(f[static_cast<size_t>(i)]) - m.position(f[static_cast<size_t>(j)])).norm();
}

/// Smallest angle of the triangle the features i, j, k span on mesh m.
double min_angle(const SurfaceMesh& m, const std::vector<Vertex>& f, int i, int j, int k) {
  const Vec3 p[3] = {m.position(f[static_cast<size_t>(i)]), m.position(f[static_cast<size_t>(j)]), m.position(f[static_cast<size_t>(k)])};
  double best = M_PI;
  for (int c = 0; c < 3; ++c) {
    const Vec3 u = p[(c + 1) % 3] - p[c], w = p[(c + 2) % 3] - p[c];
    const double nu = u.norm(), nw = w.norm();
    if (nu == 0 || nw == 0) return 0.0;
    best = std::min(best, std::acos(std::clamp(u.dot(w) / (nu * nw), -1.0, 1.0)));
  }
  return best;
}

/// complete_net's working state: the features on both meshes, the Voronoi lengths of the
/// chains between them, and the candidate triangles of each diagram.
struct GenusZeroCompletion {
  GenusZeroCompletion(const SurfaceMesh& a_, const std::vector<Vertex>& fa_, const SurfaceMesh& b_,
                      const std::vector<Vertex>& fb_, int genus_, const CompletionOptions& opt_)
      : a(a_), fa(fa_), b(b_), fb(fb_), genus(genus_), opt(opt_), n(static_cast<int>(fa_.size())) {}

  const SurfaceMesh& a;
  const std::vector<Vertex>& fa;
  const SurfaceMesh& b;
  const std::vector<Vertex>& fb;
  const int genus;
  const CompletionOptions& opt;
  const int n;
  std::map<Pair, double> len_a, len_b;  // Voronoi-dual chain lengths on each mesh
  double scale = 0;                     // the longest of them
  std::set<Pair> forbidden;
  std::vector<Tri> common, only_a, only_b;  // allowed dual triangles on both, on A, on B

  void check_inputs() const {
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
  }

  /// The Voronoi diagrams of both meshes: chain lengths and the dual triangles not using a
  /// forbidden pair.
  void build_diagrams() {
    const VoronoiDiagram va = geodesic_voronoi(a, fa);
    const VoronoiDiagram vb = geodesic_voronoi(b, fb);
    for (size_t i = 0; i < va.adjacent.size(); ++i) len_a[va.adjacent[i]] = va.adjacent_length[i];
    for (size_t i = 0; i < vb.adjacent.size(); ++i) len_b[vb.adjacent[i]] = vb.adjacent_length[i];
    for (const auto& [k, l] : len_a) scale = std::max(scale, l);
    for (const auto& [k, l] : len_b) scale = std::max(scale, l);
    for (const auto& f : opt.forbidden) forbidden.insert(undirected(f[0], f[1]));
    auto allowed = [&](const Tri& t) {
      for (int k = 0; k < 3; ++k)
        if (forbidden.count(undirected(t[static_cast<size_t>(k)], t[static_cast<size_t>((k + 1) % 3)]))) return false;
      return true;
    };
    std::set<Tri> tb;
    for (const auto& t : vb.triangles)
      if (allowed(t)) tb.insert(t);
    only_b.assign(tb.begin(), tb.end());
    for (const auto& t : va.triangles)
      if (allowed(t)) {
        only_a.push_back(t);
        if (tb.count(t)) common.push_back(t);
      }
  }

  /// Combined length of a chain: Voronoi path lengths where the regions touch, otherwise a
  /// straight-line estimate made dearer so that touching pairs are preferred.
  double combined(int i, int j) const {
    const Pair k = undirected(i, j);
    auto ia = len_a.find(k), ib = len_b.find(k);
    const double la = ia != len_a.end() ? ia->second : 2.0 * euclid(a, fa, i, j);
    const double lb = ib != len_b.end() ? ib->second : 2.0 * euclid(b, fb, i, j);
    return la + lb;
  }

  /// Slivers: penalise triangles with a small angle at a feature (measured on both meshes).
  double tri_cost(int i, int j, int k) const {
    const double ang = std::min(min_angle(a, fa, i, j, k), min_angle(b, fb, i, j, k));
    const double sliver = 10.0 * M_PI / 180.0;
    return ang < sliver ? scale * (sliver - ang) / sliver : 0.0;
  }

  /// `tris` without conflicts, its holes triangulated; empty (and `why` set) when that does not
  /// give a closed triangulation.
  std::vector<Tri> attempt(std::vector<Tri> tris, std::string* why) const {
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
    auto tri = [&](int i, int j, int k) { return tri_cost(i, j, k); };
    for (const auto& loop : loops) {
      std::vector<Tri> fill;
      auto cost = [&](int i, int j) {
        return edges.count(undirected(i, j)) || forbidden.count(undirected(i, j)) ? std::numeric_limits<double>::infinity()
                                                                                  : combined(i, j);
      };
      if (!triangulate_hole(loop, cost, tri, &fill)) {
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
  }

  /// Fallback: a maximal planar graph grown greedily from the chains that are Voronoi-dual on
  /// both meshes, then on one, then any pair, shortest combined length first. On a sphere every
  /// embedding of a planar graph can be realised with the features where they are, so the
  /// consistent router can route it; the Voronoi-dual chains keep it short. Empty when the
  /// graph does not close into a triangulation.
  std::vector<Tri> planar_fallback() const {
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
    if (edges.size() != target || tris.size() != static_cast<size_t>(2 * n - 4)) return {};
    return oriented_by_a(std::move(tris));
  }

  /// Orient the faces consistently: Boost's traversal order may be clockwise; make the
  /// triangulation's orientation agree with A's geometry using the first face's normal.
  /// Empty when neither orientation is a closed triangulation.
  std::vector<Tri> oriented_by_a(std::vector<Tri> tris) const {
    std::string why;
    if (!is_closed_triangulation(tris, n, genus, &why))
      for (auto& t : tris) std::swap(t[1], t[2]);
    if (!is_closed_triangulation(tris, n, genus, &why)) return {};
    const Tri& t = tris.front();
    const Vec3 p0 = a.position(fa[static_cast<size_t>(t[0])]), p1 = a.position(fa[static_cast<size_t>(t[1])]),
               p2 = a.position(fa[static_cast<size_t>(t[2])]);
    Vec3 centroid = Vec3::Zero();
    for (const auto& v : fa) centroid += a.position(v);
    centroid /= static_cast<double>(n);
    if ((p1 - p0).cross(p2 - p0).dot((p0 + p1 + p2) / 3.0 - centroid) < 0)
      for (auto& tt : tris) std::swap(tt[1], tt[2]);
    return tris;
  }

  /// The drawn chains first, then the triangulation's other edges in order of combined length
  /// (shortest first, as the router prefers).
  CompletedNet assemble(const std::vector<Tri>& result) const {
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
    std::vector<std::pair<double, Pair>> add;
    for (const auto& e : tri_edges)
      if (!have.count(e)) add.push_back({combined(e[0], e[1]), e});
    std::sort(add.begin(), add.end());
    for (const auto& [l, e] : add) {
      out.chains.push_back(e);
      out.added.push_back(true);
      const Pair k = undirected(e[0], e[1]);
      out.length_a += len_a.count(k) ? len_a.at(k) : euclid(a, fa, e[0], e[1]);
      out.length_b += len_b.count(k) ? len_b.at(k) : euclid(b, fb, e[0], e[1]);
    }
    out.triangles = result;
    return out;
  }
};

}  // namespace

CompletedNet complete_net(const SurfaceMesh& a, const std::vector<Vertex>& fa, const SurfaceMesh& b,
                          const std::vector<Vertex>& fb, int genus, const CompletionOptions& opt) {
  GenusZeroCompletion st(a, fa, b, fb, genus, opt);
  st.check_inputs();
  st.build_diagrams();
  std::string why_common, why_a, why_b;
  std::vector<Tri> result = st.attempt(st.common, &why_common);
  if (result.empty()) result = st.attempt(st.only_a, &why_a);
  if (result.empty()) result = st.attempt(st.only_b, &why_b);
  if (result.empty() && genus == 0) result = st.planar_fallback();
  const int n = st.n;
  if (result.empty())
    throw Error(ErrorCode::kInvalidFeatures,
                "cannot complete the net: the " + std::to_string(n) +
                    " features do not cut the surface into triangular patches (" + why_common + "; A alone: " +
                    why_a + "; B alone: " + why_b + ")" +
                    (genus > 0 ? "; on a torus the features must spread around the handle in both directions" : ""),
                {{"features", n}, {"reason", why_common}});
  return st.assemble(result);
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
