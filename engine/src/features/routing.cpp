#include "polymorph/features/routing.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

namespace polymorph {

namespace {
constexpr int kFree = -1;
constexpr int kFeature = -2;
}  // namespace

bool same_cyclic_order(const std::vector<int>& a, const std::vector<int>& b) {
  if (a.size() != b.size()) return false;
  if (a.empty()) return true;
  auto it = std::find(b.begin(), b.end(), a[0]);
  if (it == b.end()) return false;
  const size_t off = static_cast<size_t>(it - b.begin()), n = a.size();
  for (size_t k = 0; k < n; ++k)
    if (a[k] != b[(k + off) % n]) return false;
  return true;
}

MeshNet::MeshNet(SurfaceMesh mesh, std::vector<Vertex> features, std::vector<std::pair<int, int>> chain_ends,
                 std::string name, std::vector<std::array<int, 2>> cocycle)
    : mesh_(std::move(mesh)), features_(std::move(features)), ends_(std::move(chain_ends)),
      paths_(ends_.size()), name_(std::move(name)), cocycle_(std::move(cocycle)) {
  POLYMORPH_CHECK(cocycle_.empty() || cocycle_.size() == mesh_.n_edges(), "cocycle has the wrong number of edges");
  initial_vertices_ = mesh_.n_vertices();
  initial_faces_ = mesh_.n_faces();
  grow_marks();
  for (Vertex f : features_) vmark_[static_cast<size_t>(f.idx())] = kFeature;
  // Edges between two features are chords from the start.
  std::vector<Edge> chords;
  for (Vertex f : features_)
    for (Halfedge h : mesh_.outgoing(f))
      if (vmark_[static_cast<size_t>(mesh_.to_vertex(h).idx())] == kFeature && mesh_.to_vertex(h) > f)
        chords.push_back(SurfaceMesh::edge(h));
  for (Edge e : chords) {
    split(e, 0.5);
  }
}

void MeshNet::grow_marks() {
  vmark_.resize(mesh_.n_vertices(), kFree);
  emark_.resize(mesh_.n_edges(), -1);
  // The A* scratch also holds route()'s chord nodes (vertices + edges): grown, never shrunk, so a
  // split does not make the next search refill it.
  const size_t n = std::max(dist_.size(), mesh_.n_vertices());
  dist_.resize(n);
  parent_.resize(n);
  stamp_.resize(n, 0);
  closed_.resize(n, 0);
  goal_.resize(n, 0);
}

Vertex MeshNet::split(Edge e, double t) {
  if (cocycle_.empty()) {
    const Vertex m = mesh_.split_edge(e, t);
    grow_marks();
    return m;
  }
  // a->b keeps its value on a->m; m->b gets 0; m->c and m->d get the values of b->c and b->d,
  // so every new face still sums to zero and every path keeps its class.
  auto value = [&](Halfedge h) {
    const auto& w = cocycle_[static_cast<size_t>(SurfaceMesh::edge(h).idx())];
    return (h.idx() & 1) ? std::array<int, 2>{-w[0], -w[1]} : w;
  };
  const Halfedge h = SurfaceMesh::halfedge(e, 0), o = SurfaceMesh::opposite(h);
  const Vertex b = mesh_.to_vertex(h);
  const bool hf = !mesh_.is_boundary(h), of = !mesh_.is_boundary(o);
  const Vertex c = hf ? mesh_.to_vertex(mesh_.next(h)) : Vertex(), d = of ? mesh_.to_vertex(mesh_.next(o)) : Vertex();
  const auto wbc = hf ? value(mesh_.find_halfedge(b, c)) : std::array<int, 2>{0, 0};
  const auto wbd = of ? value(mesh_.find_halfedge(b, d)) : std::array<int, 2>{0, 0};
  const Vertex m = mesh_.split_edge(e, t);
  grow_marks();
  cocycle_.resize(mesh_.n_edges(), {0, 0});
  auto set = [&](Halfedge x, std::array<int, 2> v) {
    cocycle_[static_cast<size_t>(SurfaceMesh::edge(x).idx())] = (x.idx() & 1) ? std::array<int, 2>{-v[0], -v[1]} : v;
  };
  set(mesh_.find_halfedge(m, b), {0, 0});
  if (hf) set(mesh_.find_halfedge(m, c), wbc);
  if (of) set(mesh_.find_halfedge(m, d), wbd);
  return m;
}

std::array<int, 2> MeshNet::path_class(int c) const {
  std::array<int, 2> s{0, 0};
  if (cocycle_.empty()) return s;
  const auto& p = path(c);
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    const Halfedge h = mesh_.find_halfedge(p[k], p[k + 1]);
    const auto& w = cocycle_[static_cast<size_t>(SurfaceMesh::edge(h).idx())];
    const int sign = (h.idx() & 1) ? -1 : 1;
    s[0] += sign * w[0];
    s[1] += sign * w[1];
  }
  return s;
}

double MeshNet::path_length(int c) const {
  const auto& p = path(c);
  double len = 0;
  for (size_t k = 0; k + 1 < p.size(); ++k) len += (mesh_.position(p[k + 1]) - mesh_.position(p[k])).norm();
  return len;
}

int MeshNet::dart_at(Vertex v, Halfedge h) const {
  const int c = emark_[static_cast<size_t>(SurfaceMesh::edge(h).idx())];
  if (c < 0) return -1;
  const Vertex from = features_[static_cast<size_t>(ends_[static_cast<size_t>(c)].first)];
  return dart_of(c, from != v);
}

std::vector<int> MeshNet::rotation_at(int i) const {
  std::vector<int> out;
  const Vertex v = features_[static_cast<size_t>(i)];
  if (!v.is_valid()) return out;
  for (Halfedge h : mesh_.outgoing(v)) {
    const int d = dart_at(v, h);
    if (d >= 0) out.push_back(d);
  }
  return out;
}

Rotation MeshNet::rotation() const {
  Rotation r(features_.size());
  for (size_t i = 0; i < features_.size(); ++i) r[i] = rotation_at(static_cast<int>(i));
  return r;
}

std::vector<Halfedge> MeshNet::allowed_out(int feature, int dart, const Rotation* target, bool chords,
                                           std::vector<Edge>* gap_chords) const {
  const Vertex v = features_[static_cast<size_t>(feature)];
  const std::vector<Halfedge> outs = mesh_.outgoing(v);
  const size_t n = outs.size();
  std::vector<int> darts(n, -1);
  bool any = false;
  for (size_t k = 0; k < n; ++k) {
    darts[k] = dart_at(v, outs[k]);
    any = any || darts[k] >= 0;
  }
  auto free_edge = [&](size_t k) {  // outside the net, to a free vertex (or, with `chords`, any vertex)
    return darts[k] < 0 && (chords || vmark_[static_cast<size_t>(mesh_.to_vertex(outs[k]).idx())] == kFree);
  };
  // The face between spokes k and k + 1 (either one's face, by orientation) and its edge
  // opposite the feature, when that edge is a chord: splitting it gives the feature a new spoke
  // in that gap.
  auto gap = [&](size_t k) {
    if (!gap_chords || n < 2) return;
    const size_t k1 = (k + 1) % n;
    for (Halfedge h : {outs[k], outs[k1]}) {
      if (mesh_.is_boundary(h)) continue;
      const Halfedge other = SurfaceMesh::opposite(mesh_.prev(h));  // the face's other spoke
      if (other != (h == outs[k] ? outs[k1] : outs[k])) continue;
      const Halfedge across = mesh_.next(h);
      const Edge e = SurfaceMesh::edge(across);
      if (emark_[static_cast<size_t>(e.idx())] < 0 && vmark_[static_cast<size_t>(mesh_.from_vertex(across).idx())] != kFree &&
          vmark_[static_cast<size_t>(mesh_.to_vertex(across).idx())] != kFree)
        gap_chords->push_back(e);
      return;
    }
  };
  std::vector<Halfedge> res;
  if (!target || !any) {
    for (size_t k = 0; k < n; ++k) {
      if (free_edge(k)) res.push_back(outs[k]);
      gap(k);
    }
    return res;
  }
  const std::vector<int>& t = (*target)[static_cast<size_t>(feature)];
  const auto pos = std::find(t.begin(), t.end(), dart);
  POLYMORPH_CHECK(pos != t.end(), "target rotation of feature " + std::to_string(feature) + " lacks dart " + std::to_string(dart));
  const size_t m = t.size(), p = static_cast<size_t>(pos - t.begin());
  auto slot_of = [&](int d) -> int {
    for (size_t k = 0; k < n; ++k)
      if (darts[k] == d) return static_cast<int>(k);
    return -1;
  };
  int kp = -1, ks = -1;
  for (size_t s = 1; s < m && kp < 0; ++s) kp = slot_of(t[(p + m - s) % m]);
  for (size_t s = 1; s < m && ks < 0; ++s) ks = slot_of(t[(p + s) % m]);
  POLYMORPH_CHECK(kp >= 0 && ks >= 0, "embedded chains at feature " + std::to_string(feature) + " are not in the target rotation");
  // Halfedges strictly counter-clockwise after kp and before ks (and the gaps from kp to ks).
  gap(static_cast<size_t>(kp));
  for (size_t s = 1; s < n; ++s) {
    const size_t k = (static_cast<size_t>(kp) + s) % n;
    if (static_cast<int>(k) == ks) break;
    if (free_edge(k)) res.push_back(outs[k]);
    gap(k);
  }
  return res;
}

/// One A* query of route() over the graph of the search: the free vertices, and one node per
/// chord (an edge outside the net between two net vertices) standing for the vertex that
/// splitting the chord at its midpoint would create. Such a node is adjacent to the free apexes
/// of the chord's two faces, to the chords it shares a face with and, at the ends, where the
/// chord leaves a feature in an allowed slot.
struct MeshNet::RouteSearch {
  using Item = std::pair<double, int>;

  MeshNet& net;  // its A* scratch (dist_, parent_, stamps) is written
  const SurfaceMesh& mesh;
  const size_t nv;
  const bool chords_ok;  // false while search positions are set: no chord is split
  const unsigned q;      // the query's stamp
  Vec3 gp;               // position of the goal feature
  std::priority_queue<Item, std::vector<Item>, std::greater<>> open;

  bool is_free(Vertex v) const { return net.vmark_[static_cast<size_t>(v.idx())] == kFree; }
  bool is_chord(Edge e) const {
    const Halfedge h = SurfaceMesh::halfedge(e, 0);
    return chords_ok && net.emark_[static_cast<size_t>(e.idx())] < 0 && !is_free(mesh.to_vertex(h)) && !is_free(mesh.from_vertex(h));
  }
  const Vec3& pos(Vertex v) const {
    return net.search_pos_ ? (*net.search_pos_)[static_cast<size_t>(v.idx())] : mesh.position(v);
  }
  int chord_node(Edge e) const { return static_cast<int>(nv) + e.idx(); }
  int node_of(Halfedge out) const {  // a feature's allowed halfedge -> node
    const Vertex w = mesh.to_vertex(out);
    return is_free(w) ? w.idx() : chord_node(SurfaceMesh::edge(out));
  }
  // Passing a chord costs its length on top, so the search prefers existing free vertices and
  // refines only where they leave no room.
  double chord_penalty(Edge e) const {
    const Halfedge h = SurfaceMesh::halfedge(e, 0);
    return (pos(mesh.to_vertex(h)) - pos(mesh.from_vertex(h))).norm();
  }
  Vec3 where(int node) const {
    if (node < static_cast<int>(nv)) return pos(Vertex(node));
    const Halfedge h = SurfaceMesh::halfedge(Edge(node - static_cast<int>(nv)), 0);
    return 0.5 * (pos(mesh.from_vertex(h)) + pos(mesh.to_vertex(h)));
  }
  void relax(int w, const Vec3& wp, double d, int from) {
    const size_t wi = static_cast<size_t>(w);
    if (net.closed_[wi] == q) return;
    if (net.stamp_[wi] != q || d < net.dist_[wi]) {
      net.stamp_[wi] = q;
      net.dist_[wi] = d;
      net.parent_[wi] = from;
      open.push({d + (wp - gp).norm(), w});
    }
  }
  /// Relaxes the neighbours of node vi (at distance dv): around a vertex, the free vertices and
  /// the chords facing it; around a chord, its faces' free apexes and other chords.
  void expand(int vi, double dv) {
    const Vec3 vp = where(vi);
    auto step = [&](int w) {
      const Vec3 wp = where(w);
      double d = dv + (wp - vp).norm();
      if (w >= static_cast<int>(nv)) d += chord_penalty(Edge(w - static_cast<int>(nv)));
      relax(w, wp, d, vi);
    };
    if (vi < static_cast<int>(nv)) {
      const Halfedge start = mesh.halfedge(Vertex(vi));
      Halfedge h = start;
      do {
        const Vertex w = mesh.to_vertex(h);
        if (is_free(w)) step(w.idx());
        if (!mesh.is_boundary(h)) {
          const Edge across = SurfaceMesh::edge(mesh.next(h));  // the edge facing vi in this face
          if (is_chord(across)) step(chord_node(across));
        }
        h = mesh.next(SurfaceMesh::opposite(h));
      } while (h != start);
    } else {
      const Halfedge h0 = SurfaceMesh::halfedge(Edge(vi - static_cast<int>(nv)), 0);
      for (Halfedge h : {h0, SurfaceMesh::opposite(h0)}) {
        if (mesh.is_boundary(h)) continue;
        const Vertex apex = mesh.to_vertex(mesh.next(h));
        if (is_free(apex)) step(apex.idx());
        for (Halfedge k : {mesh.next(h), mesh.prev(h)}) {
          const Edge e = SurfaceMesh::edge(k);
          if (is_chord(e)) step(chord_node(e));
        }
      }
    }
  }
  /// Runs the search from the open nodes to feature vertex g; true when it is reached.
  bool run(Vertex g) {
    while (!open.empty()) {
      const int vi = open.top().second;
      open.pop();
      const size_t vs = static_cast<size_t>(vi);
      if (net.closed_[vs] == q) continue;
      net.closed_[vs] = q;
      if (vi == g.idx()) return true;
      const double dv = net.dist_[vs];
      if (net.goal_[vs] == q) relax(g.idx(), gp, dv + (where(vi) - gp).norm(), vi);
      expand(vi, dv);
    }
    return false;
  }
};

unsigned MeshNet::begin_query(size_t nodes) {
  if (dist_.size() < nodes) {
    dist_.resize(nodes);
    parent_.resize(nodes);
    stamp_.resize(nodes, 0);
    closed_.resize(nodes, 0);
    goal_.resize(nodes, 0);
  }
  if (++query_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    std::fill(closed_.begin(), closed_.end(), 0u);
    std::fill(goal_.begin(), goal_.end(), 0u);
    query_ = 1;
  }
  return query_;
}

bool MeshNet::route(int c, const Rotation* target, bool refine_after) {
  POLYMORPH_CHECK(!routed(c), "chain " + std::to_string(c) + " is already routed");
  const auto [fa, fb] = ends_[static_cast<size_t>(c)];
  const Vertex s = features_[static_cast<size_t>(fa)], g = features_[static_cast<size_t>(fb)];
  // A* over the free vertices and the chords (RouteSearch). Only the chords the shortest path
  // runs through are split: no eager refinement.
  std::vector<Edge> gaps_s, gaps_g;
  // With search positions set (a trial route that may be thrown away) no chord is split.
  const bool chords_ok = search_pos_ == nullptr;
  const auto out_s = allowed_out(fa, dart_of(c, false), target, chords_ok, chords_ok ? &gaps_s : nullptr);
  const auto out_g = allowed_out(fb, dart_of(c, true), target, chords_ok, chords_ok ? &gaps_g : nullptr);
  if ((out_s.empty() && gaps_s.empty()) || (out_g.empty() && gaps_g.empty())) return false;
  const size_t nv = mesh_.n_vertices();
  const unsigned q = begin_query(nv + mesh_.n_edges());
  RouteSearch search{*this, mesh_, nv, chords_ok, q, Vec3::Zero(), {}};
  for (Halfedge h : out_g) goal_[static_cast<size_t>(search.node_of(h))] = q;
  for (Edge e : gaps_g) goal_[static_cast<size_t>(search.chord_node(e))] = q;
  search.gp = search.pos(g);
  for (Halfedge h : out_s) {
    const int w = search.node_of(h);
    const Vec3 wp = search.where(w);
    const double pen = w >= static_cast<int>(nv) ? search.chord_penalty(SurfaceMesh::edge(h)) : 0.0;
    search.relax(w, wp, (wp - search.pos(s)).norm() + pen, s.idx());
  }
  for (Edge e : gaps_s) {
    const int w = search.chord_node(e);
    const Vec3 wp = search.where(w);
    search.relax(w, wp, (wp - search.pos(s)).norm() + search.chord_penalty(e), s.idx());
  }
  if (!search.run(g)) return false;
  return embed_found(c, s, g, refine_after);
}

bool MeshNet::embed_found(int c, Vertex s, Vertex g, bool refine_after) {
  const size_t nv = mesh_.n_vertices();
  std::vector<int> nodes_path;
  for (int v = g.idx(); v != s.idx(); v = parent_[static_cast<size_t>(v)]) nodes_path.push_back(v);
  nodes_path.push_back(s.idx());
  std::reverse(nodes_path.begin(), nodes_path.end());
  // Split the chords the path runs through, in path order (each midpoint is then adjacent to
  // the path's previous and next node).
  std::vector<Vertex> p;
  p.reserve(nodes_path.size());
  for (int node : nodes_path)
    p.push_back(node < static_cast<int>(nv) ? Vertex(node) : split(Edge(node - static_cast<int>(nv)), 0.5));
  for (size_t k = 0; k + 1 < p.size(); ++k)
    if (!mesh_.find_edge(p[k], p[k + 1]).is_valid()) return false;  // a degenerate fan; the caller refines and retries
  embed(c, p, refine_after);
  return true;
}

void MeshNet::embed(int c, const std::vector<Vertex>& p, bool refine_after) {
  const auto [fa, fb] = ends_[static_cast<size_t>(c)];
  POLYMORPH_CHECK(!routed(c), "chain " + std::to_string(c) + " is already routed");
  POLYMORPH_CHECK(p.size() >= 2 && p.front() == features_[static_cast<size_t>(fa)] &&
                      p.back() == features_[static_cast<size_t>(fb)],
                  "path of chain " + std::to_string(c) + " does not join its features");
  std::vector<Edge> es;
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    const Edge e = mesh_.find_edge(p[k], p[k + 1]);
    POLYMORPH_CHECK(e.is_valid() && emark_[static_cast<size_t>(e.idx())] < 0,
                    "path of chain " + std::to_string(c) + " uses a missing or taken edge");
    if (k > 0) POLYMORPH_CHECK(vmark_[static_cast<size_t>(p[k].idx())] == kFree, "path of chain " + std::to_string(c) + " crosses the net");
    es.push_back(e);
  }
  for (size_t k = 1; k + 1 < p.size(); ++k) vmark_[static_cast<size_t>(p[k].idx())] = c;
  for (Edge e : es) emark_[static_cast<size_t>(e.idx())] = c;
  paths_[static_cast<size_t>(c)] = p;
  if (refine_after) split_chords_along(p);
}

void MeshNet::unroute(int c) {
  auto& p = paths_[static_cast<size_t>(c)];
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    if (k > 0) vmark_[static_cast<size_t>(p[k].idx())] = kFree;
    emark_[static_cast<size_t>(mesh_.find_edge(p[k], p[k + 1]).idx())] = -1;
  }
  p.clear();
}

void MeshNet::split_chords_along(const std::vector<Vertex>& p) {
  std::vector<Edge> chords;
  for (Vertex v : p)
    for (Halfedge h : mesh_.outgoing(v)) {
      const Edge e = SurfaceMesh::edge(h);
      if (emark_[static_cast<size_t>(e.idx())] < 0 && vmark_[static_cast<size_t>(mesh_.to_vertex(h).idx())] != kFree)
        chords.push_back(e);
    }
  std::sort(chords.begin(), chords.end());
  chords.erase(std::unique(chords.begin(), chords.end()), chords.end());
  for (Edge e : chords) {
    split(e, 0.5);
  }
}

size_t MeshNet::split_all_chords() {
  std::vector<Edge> chords;
  for (size_t i = 0; i < mesh_.n_edges(); ++i) {
    const Edge e(static_cast<int>(i));
    const Halfedge h = SurfaceMesh::halfedge(e, 0);
    if (emark_[i] < 0 && vmark_[static_cast<size_t>(mesh_.to_vertex(h).idx())] != kFree &&
        vmark_[static_cast<size_t>(mesh_.from_vertex(h).idx())] != kFree)
      chords.push_back(e);
  }
  for (Edge e : chords) {
    split(e, 0.5);
  }
  return chords.size();
}

void MeshNet::move_feature(int i, Vertex v) {
  POLYMORPH_CHECK(vmark_[static_cast<size_t>(v.idx())] == kFree, "vertex " + std::to_string(v.idx()) + " is on the net");
  vmark_[static_cast<size_t>(features_[static_cast<size_t>(i)].idx())] = kFree;
  features_[static_cast<size_t>(i)] = v;
  vmark_[static_cast<size_t>(v.idx())] = kFeature;
  split_chords_along({v});
}

void MeshNet::remove_feature(int i) {
  Vertex& v = features_[static_cast<size_t>(i)];
  if (v.is_valid()) vmark_[static_cast<size_t>(v.idx())] = kFree;
  v = Vertex();
}

int MeshNet::add_feature(Vertex v) {
  POLYMORPH_CHECK(vmark_[static_cast<size_t>(v.idx())] == kFree, "vertex " + std::to_string(v.idx()) + " is on the net");
  features_.push_back(v);
  vmark_[static_cast<size_t>(v.idx())] = kFeature;
  split_chords_along({v});
  return static_cast<int>(features_.size() - 1);
}

int MeshNet::add_chain(int from, int to) {
  ends_.emplace_back(from, to);
  paths_.emplace_back();
  return static_cast<int>(ends_.size() - 1);
}

void MeshNet::set_chain_ends(int c, int from, int to) {
  POLYMORPH_CHECK(!routed(c), "chain " + std::to_string(c) + " is routed");
  ends_[static_cast<size_t>(c)] = {from, to};
}

size_t MeshNet::vertex_at_arclength(int c, double fraction) {
  auto& p = paths_[static_cast<size_t>(c)];
  POLYMORPH_CHECK(p.size() >= 2, "chain " + std::to_string(c) + " is not routed");
  const double total = path_length(c), target = std::clamp(fraction, 0.0, 1.0) * total;
  double acc = 0;
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    const double len = (mesh_.position(p[k + 1]) - mesh_.position(p[k])).norm();
    if (acc + len < target && k + 2 < p.size()) {
      acc += len;
      continue;
    }
    // The point lies on segment k..k+1: take an inner vertex close to it, else split the edge.
    const double t = len > 0 ? std::clamp((target - acc) / len, 0.0, 1.0) : 0.5;
    constexpr double kTol = 0.05;
    if (t < kTol && k > 0) return k;
    if (t > 1 - kTol && k + 2 < p.size()) return k + 1;
    const double ts = std::clamp(t, 0.1, 0.9);
    const Halfedge h = mesh_.find_halfedge(p[k], p[k + 1]);
    const Edge e = SurfaceMesh::edge(h);
    const bool along = SurfaceMesh::halfedge(e, 0) == h;
    const Vertex b = mesh_.to_vertex(SurfaceMesh::halfedge(e, 0));
    const Vertex m = split(e, along ? ts : 1 - ts);
    emark_[static_cast<size_t>(mesh_.find_edge(m, b).idx())] = c;
    vmark_[static_cast<size_t>(m.idx())] = c;
    p.insert(p.begin() + static_cast<std::ptrdiff_t>(k + 1), m);
    split_chords_along({m});
    return k + 1;
  }
  return p.size() / 2;
}

}  // namespace polymorph
