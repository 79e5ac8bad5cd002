// Net completion on a torus (genus 1), cutting the handle first: two loops of chains through a
// common base feature that cross once cut the torus into a disk, triangulated as on a sphere.
// Genus 0 is in net_completion.cpp; the shared pieces in net_completion_shared.cpp.

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <queue>
#include <set>
#include <unordered_map>

#include "net_completion_shared.h"
#include "polymorph/features/net_completion.h"
#include "polymorph/features/path_finder.h"

namespace polymorph::features {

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

using completion_detail::is_closed_triangulation;
using completion_detail::Pair;
using completion_detail::planar;
using completion_detail::planar_faces;
using completion_detail::Tri;
using completion_detail::undirected;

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

/// "f-g-h and f-i-j": the features along two loops, for the messages.
std::string loops_text(const std::vector<int>& alpha, const std::vector<int>& beta) {
  std::string text;
  for (const auto* loop : {&alpha, &beta}) {
    if (loop == &beta) text += " and ";
    for (size_t k = 0; k < loop->size(); ++k) {
      if (k) text += "-";
      text += std::to_string((*loop)[k]);
    }
  }
  return text;
}

/// One try at cutting the handle through a base feature: the two loops, their embedding on
/// scratch nets, and the triangulation of the disk they cut.
struct HandleCut {
  int base = 0;
  std::vector<int> alpha, beta;  // features along each loop, starting at the base
  std::vector<Cls> want[2];      // class each loop chain must have on A and on B
  std::vector<std::pair<int, int>> ends;  // the loop chains: alpha's, then beta's
  std::unique_ptr<MeshNet> nets[2];
  std::string loop_text;  // "f-g-h and f-i-j", for the messages
  // The disk: nodes are its corners, then the features inside it (label: feature of a node);
  // cost[x][y] is half the free distance from corner x to node y on A plus that on B.
  size_t n_corners = 0;
  std::vector<int> label;
  std::vector<std::vector<double>> cost;
  std::vector<Pair> added;  // node pairs joined inside the disk
  std::vector<Tri> tris;    // the patches as feature triangles
};

/// complete_torus_net's working state: the features on both meshes, the graph of chains that
/// can join them with their homology classes, and the reason of the try that got furthest.
struct TorusCompletion {
  TorusCompletion(const SurfaceMesh& a_, const std::vector<Vertex>& fa_, const SurfaceMesh& b_,
                  const std::vector<Vertex>& fb_, const CompletionOptions& opt_)
      : a(a_), fa(fa_), b(b_), fb(fb_), opt(opt_), n(static_cast<int>(fa_.size())) {}

  const SurfaceMesh& a;
  const std::vector<Vertex>& fa;
  const SurfaceMesh& b;
  const std::vector<Vertex>& fb;
  const CompletionOptions& opt;
  const int n;
  std::set<Pair> forbidden;
  std::vector<Cls> wa, wb;  // the cocycles of A and B
  std::vector<std::vector<HEdge>> adj;  // feature graph
  // The reason from the attempt that got furthest (stage: 1 no second loop, 2 loops not
  // embeddable alike, 3 cut disk not triangulable, 4 triangulation against the loops).
  std::string why = "no feature has a loop of chains around the handle on both meshes";
  int why_stage = 0;

  void note(int stage, std::string text) {
    if (stage > why_stage) why_stage = stage, why = std::move(text);
  }

  void check_inputs() const {
    POLYMORPH_CHECK(fa.size() == fb.size(), "feature lists differ in length");
    if (n < 7)
      throw Error(ErrorCode::kInvalidFeatures,
                  "net completion needs at least 7 features on a genus-1 surface, got " + std::to_string(n),
                  {{"features", n}, {"minimum", 7}});
    if (!opt.existing.empty())
      throw Error(ErrorCode::kInvalidFeatures, "cutting the handle first needs a net without drawn chains");
  }

  /// Feature graph: pairs that are Voronoi neighbours on both meshes, each way they touch.
  void build_feature_graph() {
    for (const auto& f : opt.forbidden) forbidden.insert(undirected(f[0], f[1]));
    wa = torus_cocycle(a);
    wb = torus_cocycle(b);
    const auto pa = dual_paths(a, fa, wa), pb = dual_paths(b, fb, wb);
    adj.assign(static_cast<size_t>(n), {});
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
  }

  /// The two loops through the base: alpha, a shortest cycle round the handle on both meshes,
  /// and beta, one crossing it once. False when there is none.
  bool find_loops(HandleCut& cut) {
    const int base = cut.base;
    std::vector<char> avoid(static_cast<size_t>(n), 0);
    const std::vector<Step> alpha_steps = shortest_cycle(adj, base, avoid, [](Cls x, Cls y) {
      return x != Cls{0, 0} && y != Cls{0, 0} && primitive(x) && primitive(y);
    });
    if (alpha_steps.empty()) return false;
    for (const Step& st : alpha_steps) cut.alpha.push_back(st.node);
    Cls alpha_a{0, 0}, alpha_b{0, 0};
    for (const Step& st : alpha_steps) alpha_a = alpha_a + st.ca, alpha_b = alpha_b + st.cb;
    for (int f : cut.alpha) avoid[static_cast<size_t>(f)] = 1;
    const std::vector<Step> beta_steps = shortest_cycle(adj, base, avoid, [&](Cls x, Cls y) {
      return std::abs(det(x, alpha_a)) == 1 && std::abs(det(y, alpha_b)) == 1;
    });
    for (const Step& st : beta_steps) cut.beta.push_back(st.node);
    // Class each loop chain must have on A and on B: the one of the dual path it follows.
    for (const auto* steps : {&alpha_steps, &beta_steps})
      for (size_t k = 0; k < steps->size(); ++k) {
        const Step& next = (*steps)[(k + 1) % steps->size()];
        cut.want[0].push_back(next.ca);
        cut.want[1].push_back(next.cb);
      }
    if (cut.beta.empty()) {
      note(1, "the features on the loop round the handle through feature " + std::to_string(base) +
                  " leave no second loop that crosses it once on both meshes");
      return false;
    }
    return true;
  }

  /// Embeds both loops on scratch nets, crossing at the base one way or the other, each chain
  /// in its class; true when both meshes then see the cut disk's corners in the same order.
  bool embed_loops(HandleCut& cut) {
    const std::vector<int>& alpha = cut.alpha;
    const std::vector<int>& beta = cut.beta;
    auto& ends = cut.ends;
    for (const auto* loop : {&alpha, &beta})
      for (size_t k = 0; k < loop->size(); ++k) ends.emplace_back((*loop)[k], (*loop)[(k + 1) % loop->size()]);
    const int na = static_cast<int>(alpha.size()), nb = static_cast<int>(beta.size());
    const int alpha_out = dart_of(0, false), alpha_in = dart_of(na - 1, true);
    const int beta_out = dart_of(na, false), beta_in = dart_of(na + nb - 1, true);
    auto& nets = cut.nets;
    bool placed = false;
    cut.loop_text = loops_text(alpha, beta);
    for (int choice = 0; choice < 2 && !placed; ++choice) {
      nets[0] = std::make_unique<MeshNet>(a, fa, ends, "A", wa);
      nets[1] = std::make_unique<MeshNet>(b, fb, ends, "B", wb);
      Rotation target(static_cast<size_t>(n));
      for (int c = 0; c < na + nb; ++c) {
        target[static_cast<size_t>(ends[static_cast<size_t>(c)].first)].push_back(dart_of(c, false));
        target[static_cast<size_t>(ends[static_cast<size_t>(c)].second)].push_back(dart_of(c, true));
      }
      target[static_cast<size_t>(cut.base)] = choice == 0 ? std::vector<int>{alpha_out, beta_out, alpha_in, beta_in}
                                                          : std::vector<int>{alpha_out, beta_in, alpha_in, beta_out};
      bool ok = true;
      for (int s = 0; s < 2 && ok; ++s)
        for (int c = 0; c < na + nb && ok; ++c)
          ok = nets[s]->route(c, &target, true) && nets[s]->path_class(c) == cut.want[s][static_cast<size_t>(c)];
      if (!ok) continue;
      const auto ca = disk_corners(*nets[0]), cb = disk_corners(*nets[1]);
      bool same = ca.size() == static_cast<size_t>(2 * (na + nb)) && ca.size() == cb.size();
      for (size_t k = 0; same && k < ca.size(); ++k) same = ca[k].first == cb[k].first;
      placed = same;
    }
    if (!placed)
      note(2, "the loops " + cut.loop_text + " (through feature " + std::to_string(cut.base) +
                  ") cannot be embedded crossing once, each chain round the handle the way its Voronoi neighbours touch, on both meshes");
    return placed;
  }

  /// Nodes of the disk (its corners, then the features inside it) and the cost of joining two.
  void measure_disk(HandleCut& cut) const {
    const auto corners = disk_corners(*cut.nets[0]);
    const auto corners_b = disk_corners(*cut.nets[1]);
    const size_t m = corners.size();
    cut.n_corners = m;
    std::vector<int>& label = cut.label;
    std::map<std::pair<int, int>, int> node_of[2];
    for (size_t k = 0; k < m; ++k) {
      label.push_back(corners[k].first);
      node_of[0][corners[k]] = static_cast<int>(k);
      node_of[1][corners_b[k]] = static_cast<int>(k);
    }
    std::vector<char> on_loop(static_cast<size_t>(n), 0);
    for (int f : cut.alpha) on_loop[static_cast<size_t>(f)] = 1;
    for (int f : cut.beta) on_loop[static_cast<size_t>(f)] = 1;
    for (int f = 0; f < n; ++f)
      if (!on_loop[static_cast<size_t>(f)]) {
        node_of[0][{f, -1}] = static_cast<int>(label.size());
        node_of[1][{f, -1}] = static_cast<int>(label.size());
        label.push_back(f);
      }
    const size_t nn = label.size();
    cut.cost.assign(nn, std::vector<double>(nn, 0.0));
    for (int s = 0; s < 2; ++s) {
      const auto keys = sector_keys(*cut.nets[s]);
      for (const auto& [corner, node] : node_of[s]) {
        const auto d = corner_distances(*cut.nets[s], keys, node_of[s], corner.first, corner.second, nn);
        for (size_t y = 0; y < nn; ++y) cut.cost[static_cast<size_t>(node)][y] += 0.5 * d[y];
      }
    }
  }

  /// Triangulates the disk as a sphere with one more node (the outside, joined to every
  /// corner): the boundary, then the cheapest pairs that keep the graph planar and join no two
  /// features twice. Fills `edges` and cut.added; false when it does not become maximal planar.
  bool grow_disk(HandleCut& cut, std::vector<Pair>* edges) {
    const std::vector<int>& label = cut.label;
    const size_t m = cut.n_corners, nn = label.size(), inf_node = nn;
    std::set<Pair> used;
    for (size_t k = 0; k < m; ++k) {
      edges->push_back({static_cast<int>(k), static_cast<int>((k + 1) % m)});
      edges->push_back({static_cast<int>(k), static_cast<int>(inf_node)});
      used.insert(undirected(label[k], label[(k + 1) % m]));
    }
    std::vector<std::pair<double, Pair>> cand;
    for (size_t x = 0; x < nn; ++x)
      for (size_t y = x + 1; y < nn; ++y) {
        const double c = cut.cost[x][y] + cut.cost[y][x];
        if (label[x] == label[y] || !std::isfinite(c)) continue;
        cand.push_back({c, {static_cast<int>(x), static_cast<int>(y)}});
      }
    std::sort(cand.begin(), cand.end());
    const size_t total = 3 * (nn + 1) - 6;
    const int nodes = static_cast<int>(nn + 1);
    for (const auto& [c, e] : cand) {
      if (edges->size() >= total) break;
      const Pair lp = undirected(label[static_cast<size_t>(e[0])], label[static_cast<size_t>(e[1])]);
      if (used.count(lp) || forbidden.count(lp)) continue;
      edges->push_back(e);
      if (!planar(nodes, *edges)) {
        edges->pop_back();
        continue;
      }
      used.insert(lp);
      cut.added.push_back(e);
    }
    if (edges->size() != total) {
      note(3, "the disk cut by the loops " + cut.loop_text + " cannot be triangulated without joining two features twice");
      return false;
    }
    return true;
  }

  /// The inner faces of the grown graph as feature triangles, oriented so that the patch beside
  /// the first boundary side runs corner 0 -> corner 1; false when they do not close.
  bool disk_triangles(HandleCut& cut, const std::vector<Pair>& edges) {
    const std::vector<int>& label = cut.label;
    const size_t inf_node = label.size();
    auto faces = planar_faces(static_cast<int>(label.size() + 1), edges);
    bool flip = false;
    for (const auto& f : faces) {
      if (f.size() != 3 || std::find(f.begin(), f.end(), static_cast<int>(inf_node)) != f.end()) continue;
      for (int k = 0; k < 3; ++k) {
        if (f[static_cast<size_t>(k)] == 0 && f[static_cast<size_t>((k + 1) % 3)] == 1) flip = false;
        if (f[static_cast<size_t>(k)] == 1 && f[static_cast<size_t>((k + 1) % 3)] == 0) flip = true;
      }
    }
    for (const auto& f : faces) {
      if (f.size() != 3 || std::find(f.begin(), f.end(), static_cast<int>(inf_node)) != f.end()) continue;
      Tri t{label[static_cast<size_t>(f[0])], label[static_cast<size_t>(f[1])], label[static_cast<size_t>(f[2])]};
      if (flip) std::swap(t[1], t[2]);
      cut.tris.push_back(t);
    }
    std::string bad;
    if (!is_closed_triangulation(cut.tris, n, 1, &bad)) {
      note(3, "the triangulation of the disk cut by the loops " + cut.loop_text + " does not close: " + bad);
      return false;
    }
    return true;
  }

  /// The net's chains (loop chains, then the added ones, cheapest first) and the rotation the
  /// triangulation gives at every feature.
  TorusNet chains_and_rotation(HandleCut& cut) const {
    const auto& ends = cut.ends;
    const std::vector<int>& label = cut.label;
    const auto& cost = cut.cost;
    TorusNet out;
    out.loop_a = cut.alpha;
    out.loop_b = cut.beta;
    std::map<Pair, int> chain_of;
    for (size_t c = 0; c < ends.size(); ++c) {
      out.chains.push_back({ends[c].first, ends[c].second});
      chain_of[undirected(ends[c].first, ends[c].second)] = static_cast<int>(c);
    }
    out.n_loop_chains = ends.size();
    std::sort(cut.added.begin(), cut.added.end(), [&](const Pair& x, const Pair& y) {
      return cost[static_cast<size_t>(x[0])][static_cast<size_t>(x[1])] < cost[static_cast<size_t>(y[0])][static_cast<size_t>(y[1])];
    });
    for (const Pair& e : cut.added) {
      const int i = label[static_cast<size_t>(e[0])], j = label[static_cast<size_t>(e[1])];
      chain_of[undirected(i, j)] = static_cast<int>(out.chains.size());
      out.chains.push_back({i, j});
    }
    out.rotation.assign(static_cast<size_t>(n), {});
    for (int v = 0; v < n; ++v) {
      std::map<int, int> next;
      for (const Tri& t : cut.tris)
        for (int k = 0; k < 3; ++k)
          if (t[static_cast<size_t>(k)] == v) next[t[static_cast<size_t>((k + 1) % 3)]] = t[static_cast<size_t>((k + 2) % 3)];
      int cur = next.begin()->first;
      for (size_t s = 0; s < next.size(); ++s) {
        const int c = chain_of.at(undirected(v, cur));
        out.rotation[static_cast<size_t>(v)].push_back(dart_of(c, out.chains[static_cast<size_t>(c)][0] != v));
        cur = next[cur];
      }
    }
    return out;
  }

  /// The loops as embedded must run round each feature in the order the triangulation gives.
  bool agrees_with_loops(const HandleCut& cut, const TorusNet& out) {
    bool agrees = true;
    for (int s = 0; s < 2; ++s)
      for (int v = 0; v < n && agrees; ++v) {
        const auto emb = cut.nets[s]->rotation_at(v);
        std::vector<int> sub;
        for (int d : out.rotation[static_cast<size_t>(v)])
          if (std::find(emb.begin(), emb.end(), d) != emb.end()) sub.push_back(d);
        agrees = same_cyclic_order(sub, emb);
      }
    if (!agrees)
      note(4, "the triangulation of the disk cut by the loops " + cut.loop_text + " disagrees with their embedding");
    return agrees;
  }

  /// Moves the embedded loops and the refined meshes into `out`.
  static void take_embedding(HandleCut& cut, TorusNet& out) {
    for (size_t c = 0; c < cut.ends.size(); ++c) {
      out.loop_path_a.push_back(cut.nets[0]->path(static_cast<int>(c)));
      out.loop_path_b.push_back(cut.nets[1]->path(static_cast<int>(c)));
    }
    out.triangles = cut.tris;
    out.fa = cut.nets[0]->features();
    out.fb = cut.nets[1]->features();
    out.mesh_a = cut.nets[0]->release_mesh();
    out.mesh_b = cut.nets[1]->release_mesh();
  }
};

}  // namespace

TorusNet complete_torus_net(const SurfaceMesh& a, const std::vector<Vertex>& fa, const SurfaceMesh& b,
                            const std::vector<Vertex>& fb, const CompletionOptions& opt) {
  TorusCompletion st(a, fa, b, fb, opt);
  st.check_inputs();
  st.build_feature_graph();
  for (int base = 0; base < st.n; ++base) {
    HandleCut cut;
    cut.base = base;
    if (!st.find_loops(cut) || !st.embed_loops(cut)) continue;
    st.measure_disk(cut);
    std::vector<Pair> edges;
    if (!st.grow_disk(cut, &edges) || !st.disk_triangles(cut, edges)) continue;
    TorusNet out = st.chains_and_rotation(cut);
    if (!st.agrees_with_loops(cut, out)) continue;
    TorusCompletion::take_embedding(cut, out);
    return out;
  }
  throw Error(ErrorCode::kInvalidFeatures,
              "cannot cut the handle through the " + std::to_string(st.n) + " features: " + st.why +
                  "; spread the features around the handle in both directions, or add features",
              {{"features", st.n}, {"reason", st.why}});
}

}  // namespace polymorph::features
