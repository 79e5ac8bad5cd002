#include "polymorph/decompose/net_session.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <set>

#include "corridor_map.h"
#include "polymorph/core/parallel.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/path_finder.h"

namespace polymorph {

namespace {

std::string join(const std::vector<int>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s;
}

/// Canonical form of a dart cycle: rotated so that the smallest dart comes first.
std::vector<int> canonical(const std::vector<int>& cyc) {
  if (cyc.empty()) return cyc;
  const auto it = std::min_element(cyc.begin(), cyc.end());
  std::vector<int> out(it, cyc.end());
  out.insert(out.end(), cyc.begin(), it);
  return out;
}

struct RegionStats {
  long v = 0, e = 0, f = 0;
  long chi() const { return v - e + f; }
};

RegionStats stats_of(const SurfaceMesh& m, const std::vector<Face>& faces) {
  std::vector<char> ve(m.n_vertices(), 0), ee(m.n_edges(), 0);
  RegionStats s;
  s.f = static_cast<long>(faces.size());
  for (Face f : faces)
    for (Halfedge h : m.halfedges(f)) {
      const size_t vi = static_cast<size_t>(m.to_vertex(h).idx()), ei = static_cast<size_t>(SurfaceMesh::edge(h).idx());
      if (!ve[vi]) ve[vi] = 1, ++s.v;
      if (!ee[ei]) ee[ei] = 1, ++s.e;
    }
  return s;
}

}  // namespace

NetSession::NetSession(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec, const NetOptions& options)
    : options_(options), spec_(spec) {
  const int ga = mesh_genus(a), gb = mesh_genus(b);
  if (ga != gb)
    throw Error(ErrorCode::kNotHomeomorphic,
                "mesh A has genus " + std::to_string(ga) + " but mesh B has genus " + std::to_string(gb),
                {{"genus_a", ga}, {"genus_b", gb}});
  genus_ = ga;
  auto fa = resolve_features(spec, a, 'a');
  auto fb = resolve_features(spec, b, 'b');
  std::vector<std::pair<int, int>> ends;
  for (const ChainSpec& c : spec.chains) {
    ends.emplace_back(c.from, c.to);
    origin_.push_back(c.origin);
  }
  chain_alive_.assign(ends.size(), 1);
  feature_alive_.assign(fa.size(), 1);
  chain_version_.assign(ends.size(), 0);
  check_shape();
  a_ = std::make_unique<MeshNet>(a, std::move(fa), ends, "A");
  b_ = std::make_unique<MeshNet>(b, std::move(fb), ends, "B");
}

NetGraph NetSession::graph() const {
  NetGraph g;
  g.n_features = static_cast<int>(feature_alive_.size());
  for (size_t c = 0; c < chain_alive_.size(); ++c) g.chains.push_back(a_ ? a_->chain_ends(static_cast<int>(c)) : std::make_pair(spec_.chains[c].from, spec_.chains[c].to));
  return g;
}

NetGraph NetSession::live_graph(std::vector<int>* chain_ids) const {
  NetGraph g = graph();
  NetGraph out;
  out.n_features = g.n_features;
  for (size_t c = 0; c < g.chains.size(); ++c)
    if (chain_alive_[c]) {
      out.chains.push_back(g.chains[c]);
      if (chain_ids) chain_ids->push_back(static_cast<int>(c));
    }
  return out;
}

std::string NetSession::chain_name(int c) const {
  const auto [f, t] = a_ ? a_->chain_ends(c) : std::make_pair(spec_.chains[static_cast<size_t>(c)].from, spec_.chains[static_cast<size_t>(c)].to);
  return "chain " + std::to_string(c) + " (" + origin_[static_cast<size_t>(c)] + ", features " + std::to_string(f) +
         "-" + std::to_string(t) + ")";
}

std::string NetSession::order_text(const std::vector<int>& darts) const {
  std::vector<int> cs;
  for (int d : darts) cs.push_back(dart_chain(d));
  std::string s = "(";
  s += join(cs);
  s += ")";
  return s;
}

void NetSession::check_shape() const {
  const NetGraph g = live_graph();
  if (g.chains.empty()) throw Error(ErrorCode::kInvalidFeatures, "chains: the net has no chains", {{"field", "chains"}});
  const auto deg = g.degrees();
  for (size_t i = 0; i < deg.size(); ++i) {
    if (!feature_alive_[i]) continue;
    if (deg[i] == 0)
      throw Error(ErrorCode::kInvalidFeatures, "features[" + std::to_string(i) + "]: feature " + std::to_string(i) + " is on no chain (each feature needs at least two)",
                  {{"field", "features[" + std::to_string(i) + "]"}, {"feature", i}});
    if (deg[i] == 1) {
      std::string where;
      for (size_t c = 0; c < chain_alive_.size(); ++c)
        if (chain_alive_[c] && spec_chain_touches(c, static_cast<int>(i))) where = origin_[c];
      throw Error(ErrorCode::kInvalidFeatures,
                  "features[" + std::to_string(i) + "]: feature " + std::to_string(i) + " ends only one chain (" + where +
                      "); each feature needs at least two, or no patch closes around it",
                  {{"field", "features[" + std::to_string(i) + "]"}, {"feature", i}});
    }
  }
}

bool NetSession::spec_chain_touches(size_t c, int f) const {
  const auto [x, y] = a_ ? a_->chain_ends(static_cast<int>(c)) : std::make_pair(spec_.chains[c].from, spec_.chains[c].to);
  return x == f || y == f;
}

void NetSession::throw_if_canceled() const {
  if (options_.cancel && options_.cancel->load())
    throw Error(ErrorCode::kCanceled, "decomposition canceled");
}

std::vector<Vec3> NetSession::vertex_normals_near(const SurfaceMesh& m, const std::vector<Vertex>& vs) const {
  std::vector<Vec3> out;
  for (Vertex v : vs) {
    std::set<int> faces;
    std::vector<Vertex> ring = m.neighbors(v);
    ring.push_back(v);
    for (Vertex w : ring)
      for (Halfedge h : m.outgoing(w))
        if (!m.is_boundary(h)) faces.insert(m.face(h).idx());
    Vec3 n = Vec3::Zero();
    for (int f : faces) n += m.face_normal(Face(f)) * m.face_area(Face(f));
    out.push_back(n.norm() > 0 ? Vec3(n.normalized()) : Vec3(0, 0, 1));
  }
  return out;
}

void NetSession::compute_geometry() {
  std::vector<int> ids;
  const NetGraph g = live_graph(&ids);
  const size_t nc = chain_alive_.size();
  est_len_.assign(nc, 0.0);
  auto one = [&](const MeshNet& net, Rotation& geo, std::vector<char>& clear) {
    const SurfaceMesh& m = net.mesh();
    PathFinder pf(m);
    const auto normals = vertex_normals_near(m, net.features());
    std::vector<std::vector<std::pair<double, int>>> around(net.features().size());
    clear.assign(net.features().size(), 1);
    for (int c : ids) {
      const auto [f, t] = net.chain_ends(c);
      const PathResult r = pf.shortest_path(net.features()[static_cast<size_t>(f)].idx(), net.features()[static_cast<size_t>(t)].idx());
      if (!r.found())
        throw Error(ErrorCode::kRoutingFailed, chain_name(c) + ": its features are not connected on mesh " + net.name());
      est_len_[static_cast<size_t>(c)] += r.length;
      for (int end = 0; end < 2; ++end) {
        const int feat = end == 0 ? f : t;
        std::vector<Vertex> p = r.vertices;
        if (end == 1) std::reverse(p.begin(), p.end());
        // Direction of the chord to the other end, in the tangent plane: robust for the
        // global sense of rotation (paths out of a thin protrusion all start alike).
        const Vec3 o = m.position(p.front());
        const Vec3 q = m.position(p.back());
        const Vec3 n = normals[static_cast<size_t>(feat)];
        const Vec3 t1 = (std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(n).normalized();
        const Vec3 t2 = n.cross(t1);
        const Vec3 d = q - o;
        const double tangential = std::hypot(d.dot(t1), d.dot(t2));
        if (!(tangential >= 0.2 * d.norm())) clear[static_cast<size_t>(feat)] = 0;
        around[static_cast<size_t>(feat)].push_back({std::atan2(d.dot(t2), d.dot(t1)), dart_of(c, end == 1)});
      }
    }
    geo.assign(net.features().size(), {});
    for (size_t i = 0; i < around.size(); ++i) {
      std::sort(around[i].begin(), around[i].end());
      for (auto& [ang, d] : around[i]) geo[i].push_back(d);
      // The order is a clear fact only when the chords leave well apart (not, e.g., all up a
      // thin protrusion, where the tangent plane sees them end on).
      const size_t k = around[i].size();
      for (size_t j = 0; j < k && clear[i]; ++j) {
        double gap = around[i][(j + 1) % k].first - around[i][j].first;
        if (j + 1 == k) gap += 2.0 * std::numbers::pi;
        if (gap < 0.15) clear[i] = 0;
      }
    }
  };
  one(*a_, geo_a_, geo_clear_a_);
  one(*b_, geo_b_, geo_clear_b_);
  (void)g;
}

void NetSession::fix_chain(int c, const std::vector<Vertex>& path_a, const std::vector<Vertex>& path_b) {
  a_->embed(c, path_a, true);
  b_->embed(c, path_b, true);
}

void NetSession::set_target_rotation(Rotation rot, std::string source) {
  POLYMORPH_CHECK(rot.size() == feature_alive_.size(), "target rotation has the wrong number of features");
  hint_rotation_ = std::move(rot);
  hint_source_ = std::move(source);
  have_hint_ = true;
}

std::vector<int> NetSession::routing_order() const {
  std::vector<int> ids;
  live_graph(&ids);
  std::stable_sort(ids.begin(), ids.end(), [&](int x, int y) { return est_len_[static_cast<size_t>(x)] < est_len_[static_cast<size_t>(y)]; });
  // Chains embedded already (fix_chain) come first and join their features from the start.
  std::stable_partition(ids.begin(), ids.end(), [&](int c) { return a_->routed(c); });

  std::vector<int> parent(feature_alive_.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[static_cast<size_t>(x)] != x) x = parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    return x;
  };
  std::vector<int> tree, rest;
  for (int c : ids) {
    const auto [f, t] = a_->chain_ends(c);
    if (a_->routed(c)) {
      parent[static_cast<size_t>(find(f))] = find(t);
      tree.push_back(c);
      continue;
    }
    const int rf = find(f), rt = find(t);
    if (rf != rt) {
      parent[static_cast<size_t>(rf)] = rt;
      tree.push_back(c);
    } else {
      rest.push_back(c);
    }
  }
  tree.insert(tree.end(), rest.begin(), rest.end());
  return tree;
}

void NetSession::route_on(MeshNet& net, int c, const Rotation* target) {
  // The search splits the chords its path needs; failing that, split every chord and retry.
  if (net.route(c, target, false)) return;
  if (net.split_all_chords() > 0 && net.route(c, target, false)) return;
  std::string why = target ? "no free path between its ends leaves and enters them between the chains the net order puts beside it"
                           : "its ends lie in different regions of the chains routed before it";
  throw Error(ErrorCode::kRoutingFailed, chain_name(c) + " cannot be routed on mesh " + net.name() + ": " + why,
              {{"chain", c}, {"field", origin_[static_cast<size_t>(c)]}, {"mesh", net.name()}});
}

void NetSession::route_all() {
  compute_geometry();
  std::vector<int> ids;
  const NetGraph g = live_graph(&ids);
  if (options_.routing == Routing::kSequential) {
    for (int c : ids) {
      throw_if_canceled();
      route_on(*a_, c, nullptr);
      route_on(*b_, c, nullptr);
    }
    rotation_source_ = "sequential";
    target_ = a_->rotation();
    have_target_ = true;
    check_rotations();
    return;
  }
  int ncomp = 0;
  g.components(&ncomp);
  std::optional<Rotation> target;
  auto euler_fits = [&](const Rotation& rot) {
    const long v = static_cast<long>(std::count(feature_alive_.begin(), feature_alive_.end(), 1));
    const long e = static_cast<long>(ids.size());
    const long f = static_cast<long>(g.faces(rot).size());
    return ncomp == 1 && v - e + f == 2 - 2 * genus_;
  };
  auto oriented_by_a = [&](const Rotation& rot) {
    // Take the orientation that A's geometry votes for.
    int vote = 0;
    for (size_t i = 0; i < rot.size(); ++i) {
      if (rot[i].size() < 3) continue;
      if (same_cyclic_order(rot[i], geo_a_[i])) ++vote;
      else if (same_cyclic_order(mirrored(rot)[i], geo_a_[i])) --vote;
    }
    return vote >= 0 ? rot : mirrored(rot);
  };
  if (genus_ == 0) {
    // On a sphere every planar embedding can be routed: a connected partial net whose chains
    // leave each feature in target order always has the ends of the next chain on one region.
    auto pr = g.planar_rotation();
    if (!pr)
      throw Error(ErrorCode::kInconsistentNet,
                  "the net is not planar: its chains cannot be drawn on a genus-0 surface without crossing");
    if (ncomp == 1 && g.is_three_connected()) {
      target = oriented_by_a(*pr);  // unique up to mirror image
      rotation_source_ = "planar_embedding";
    } else if (euler_fits(geo_a_)) {
      target = geo_a_;
      rotation_source_ = "geometry_of_a";
    } else {
      target = oriented_by_a(*pr);
      rotation_source_ = "planar_embedding";
    }
  } else if (have_hint_) {
    target = hint_rotation_;
    rotation_source_ = hint_source_;
  } else if (euler_fits(geo_a_)) {
    target = geo_a_;
    rotation_source_ = "geometry_of_a";
  }
  const std::vector<int> order = routing_order();
  if (target) {
    for (int c : order) {
      throw_if_canceled();
      if (!a_->routed(c)) route_on(*a_, c, &*target);
      if (!b_->routed(c)) route_on(*b_, c, &*target);
    }
  } else {
    rotation_source_ = "routed_on_a";
    for (int c : order) {
      throw_if_canceled();
      route_on(*a_, c, nullptr);
    }
    target = a_->rotation();
    for (int c : order) {
      throw_if_canceled();
      route_on(*b_, c, &*target);
    }
  }
  target_ = *target;
  have_target_ = true;
  if (options_.straighten) straighten_all(order);
  check_rotations();
  mirror_warning();
}

namespace {

/// Faces beside chain c with all three corners on the net and none a feature: where c runs
/// next to another chain. Such a corridor, one triangle wide in 3D, becomes a wide fan of long
/// edges in the patch's polygon map, and those edges cross most of the other mesh's edges.
int corridor_faces(const MeshNet& net, int c) {
  const SurfaceMesh& m = net.mesh();
  std::vector<int> seen;
  for (Vertex v : net.path(c)) {
    if (net.vertex_mark(v) != c) continue;
    for (Halfedge h : m.outgoing(v)) {
      const Face f = m.face(h);
      if (!f.is_valid()) continue;
      bool corridor = true;
      for (Vertex w : m.vertices(f)) corridor = corridor && net.vertex_mark(w) >= 0;
      if (corridor) seen.push_back(f.idx());
    }
  }
  std::sort(seen.begin(), seen.end());
  return static_cast<int>(std::unique(seen.begin(), seen.end()) - seen.begin());
}

}  // namespace

void NetSession::straighten_on(MeshNet& net, int c) {
  const std::vector<Vertex> old = net.path(c);
  net.unroute(c);
  if (!net.route(c, &target_, false)) net.embed(c, old, false);
  // The shortest path hugs a neighbouring chain where both head the same way. Then the
  // straight line between the chain's ends in a map of its corridor (the two patches beside
  // it, mapped onto the unit disk; docs/ARCHITECTURE.md, Routing, step 7) keeps it off its
  // neighbours. That route is kept when it leaves a quarter fewer corridor faces and is at most
  // 30% longer; a route in the map splits no chord, so a rejected one leaves the mesh as it was.
  const int hugging = corridor_faces(net, c);
  if (hugging < std::max<int>(3, static_cast<int>(net.path(c).size()) / 8)) return;
  const std::vector<Vertex> shortest = net.path(c);
  const double shortest_len = net.path_length(c);
  net.unroute(c);
  const auto map = decompose_detail::corridor_map(net, shortest);
  bool mapped = false;
  if (map) {
    net.set_search_positions(&*map);
    mapped = net.route(c, &target_, false);
    net.set_search_positions(nullptr);
  }
  if (mapped && 4 * corridor_faces(net, c) < 3 * hugging && net.path_length(c) <= 1.3 * shortest_len) return;
  if (mapped) net.unroute(c);
  net.embed(c, shortest, false);
}

void NetSession::straighten_all(const std::vector<int>& order) {
  // The two meshes' nets are independent: B's chains are straightened on a second thread.
  auto run = [&](MeshNet& net) {
    for (int c : order) {
      throw_if_canceled();
      straighten_on(net, c);
    }
  };
  parallel::both(options_.threads, [&] { run(*a_); }, [&] { run(*b_); });
  for (int c : order) ++chain_version_[static_cast<size_t>(c)];
}

void NetSession::check_rotations() const {
  for (size_t i = 0; i < feature_alive_.size(); ++i) {
    if (!feature_alive_[i]) continue;
    const auto ra = a_->rotation_at(static_cast<int>(i)), rb = b_->rotation_at(static_cast<int>(i));
    if (!same_cyclic_order(ra, rb))
      throw Error(ErrorCode::kInconsistentNet,
                  "feature " + std::to_string(i) + ": its chains run in a different counter-clockwise order on A " +
                      order_text(ra) + " and on B " + order_text(rb) +
                      " (the nets are not the same embedded graph; on B the features may sit mirror-wise)",
                  {{"feature", i}});
  }
}

void NetSession::mirror_warning() {
  std::vector<int> bad;
  for (size_t i = 0; i < feature_alive_.size(); ++i) {
    if (!feature_alive_[i] || target_[i].size() < 3) continue;
    if (!geo_clear_b_[i]) continue;  // B's geometric order there is not a clear fact
    if (!same_cyclic_order(geo_b_[i], target_[i]) && same_cyclic_order(mirrored(geo_b_)[i], target_[i]))
      bad.push_back(static_cast<int>(i));
  }
  if (bad.empty()) return;
  warnings_.push_back("features " + join(bad) +
                      " sit mirror-wise on B: their chains run one way around them on A and the other way on B, so "
                      "consistent routing had to twist the chains around them (check whether two features are swapped on B)");
}

namespace {

std::string cycle_text(const std::vector<int>& cyc) {
  std::vector<int> cs;
  for (int d : cyc) cs.push_back(dart_chain(d));
  return "chains " + join(cs);
}

/// The faces on the left of a patch's boundary cycle on `net`: where its flood fill starts.
std::vector<Face> seeds_of(const MeshNet& net, const std::vector<int>& cyc) {
  const SurfaceMesh& m = net.mesh();
  std::vector<Face> seeds;
  for (int d : cyc) {
    std::vector<Vertex> p = net.path(dart_chain(d));
    if (dart_reversed(d)) std::reverse(p.begin(), p.end());
    for (size_t k = 0; k + 1 < p.size(); ++k) seeds.push_back(m.face(m.find_halfedge(p[k], p[k + 1])));
  }
  return seeds;
}

/// The faces reachable from `stack` without crossing the net; visit(f) false stops the fill
/// at f (f itself is still in the region).
template <class Visit>
std::vector<Face> flood(const MeshNet& net, std::vector<Face> stack, Visit&& visit) {
  const SurfaceMesh& m = net.mesh();
  std::vector<char> in(m.n_faces(), 0);
  std::vector<Face> region;
  std::sort(stack.begin(), stack.end());
  stack.erase(std::unique(stack.begin(), stack.end()), stack.end());
  for (Face f : stack) in[static_cast<size_t>(f.idx())] = 1;
  while (!stack.empty()) {
    const Face f = stack.back();
    stack.pop_back();
    region.push_back(f);
    if (!visit(f)) continue;
    for (Halfedge h : m.halfedges(f)) {
      if (net.edge_chain(SurfaceMesh::edge(h)) >= 0) continue;
      const Face o = m.face(SurfaceMesh::opposite(h));
      if (o.is_valid() && !in[static_cast<size_t>(o.idx())]) {
        in[static_cast<size_t>(o.idx())] = 1;
        stack.push_back(o);
      }
    }
  }
  return region;
}

}  // namespace

/// decomposition()'s work: the net's patches as dart cycles and, per mesh, the faces of each
/// patch and the patch of each face.
struct NetSession::PatchFaces {
  NetGraph all;  // all chains (dart ids use the session's chain ids)
  Rotation rot;
  std::vector<std::vector<int>> cycles;
  std::string disconnected;  // appended to the messages when the net is in pieces
  const MeshNet* nets[2] = {nullptr, nullptr};
  std::vector<std::vector<Face>> faces[2];
  std::vector<int> labels[2];
  std::vector<char> from_cache;
};

void NetSession::check_patch_cycles(const PatchFaces& w) const {
  const auto& cycles = w.cycles;
  for (size_t p = 0; p < cycles.size(); ++p) {
    std::vector<int> seen_f, seen_c;
    for (int d : cycles[p]) {
      const int f = w.all.tail(d), c = dart_chain(d);
      if (std::find(seen_c.begin(), seen_c.end(), c) != seen_c.end())
        throw Error(ErrorCode::kPatchNotDisk,
                    "patch " + std::to_string(p) + " (" + cycle_text(cycles[p]) + ") is not a disk: chain " + std::to_string(c) +
                        " has this patch on both sides (it dangles or is the only link between two parts of the net)" + w.disconnected,
                    {{"patch", p}, {"chain", c}});
      if (std::find(seen_f.begin(), seen_f.end(), f) != seen_f.end())
        throw Error(ErrorCode::kPatchNotDisk,
                    "patch " + std::to_string(p) + " (" + cycle_text(cycles[p]) + ") is not a disk: its boundary passes feature " +
                        std::to_string(f) + " twice (the net is pinched there)" + w.disconnected,
                    {{"patch", p}, {"feature", f}});
      seen_f.push_back(f);
      seen_c.push_back(c);
    }
  }
}

void NetSession::reuse_cached_patches(PatchFaces& w) {
  const auto& cycles = w.cycles;
  reused_ = 0;
  w.from_cache.assign(cycles.size(), 0);
  w.nets[0] = a_.get();
  w.nets[1] = b_.get();
  for (int s = 0; s < 2; ++s) {
    w.faces[s].assign(cycles.size(), {});
    w.labels[s].assign(w.nets[s]->mesh().n_faces(), -1);
  }
  for (size_t p = 0; p < cycles.size(); ++p) {
    auto it = cache_.find(canonical(cycles[p]));
    if (it == cache_.end()) continue;
    bool fresh = true;
    for (size_t k = 0; k < it->second.chains.size(); ++k) {
      const size_t c = static_cast<size_t>(it->second.chains[k]);
      fresh = fresh && chain_alive_[c] && chain_version_[c] == it->second.versions[k];
    }
    if (!fresh) continue;
    w.from_cache[p] = 1;
    ++reused_;
    w.faces[0][p] = it->second.faces_a;
    w.faces[1][p] = it->second.faces_b;
    for (int s = 0; s < 2; ++s)
      for (Face f : w.faces[s][p]) w.labels[s][static_cast<size_t>(f.idx())] = static_cast<int>(p);
  }
}

bool NetSession::flood_patches(PatchFaces& w, int s) const {
  const MeshNet& net = *w.nets[s];
  const auto& cycles = w.cycles;
  for (size_t p = 0; p < cycles.size(); ++p) {
    if (w.from_cache[p]) continue;
    int clash = -1;
    auto region = flood(net, seeds_of(net, cycles[p]), [&](Face f) {
      int& l = w.labels[s][static_cast<size_t>(f.idx())];
      if (l >= 0 && l != static_cast<int>(p)) {
        clash = l;
        return false;
      }
      l = static_cast<int>(p);
      return true;
    });
    if (clash >= 0) throw_merged_patches(w, s, p, clash);
    w.faces[s][p] = region;
  }
  for (size_t f = 0; f < w.labels[s].size(); ++f) {
    if (w.labels[s][f] >= 0) continue;
    if (reused_ > 0) return false;
    POLYMORPH_CHECK(false, "face " + std::to_string(f) + " of mesh " + net.name() + " is in no patch");
  }
  return true;
}

void NetSession::throw_merged_patches(const PatchFaces& w, int s, size_t p, int clash) const {
  // One region bounded by several cycles: measure it whole for the message.
  const MeshNet& net = *w.nets[s];
  const SurfaceMesh& m = net.mesh();
  const auto& cycles = w.cycles;
  auto whole = flood(net, seeds_of(net, cycles[p]), [](Face) { return true; });
  std::vector<char> inw(m.n_faces(), 0);
  for (Face f : whole) inw[static_cast<size_t>(f.idx())] = 1;
  std::vector<int> members;
  std::string bounds;
  for (size_t q = 0; q < cycles.size(); ++q)
    if (inw[static_cast<size_t>(seeds_of(net, cycles[q]).front().idx())]) {
      members.push_back(static_cast<int>(q));
      bounds += std::string(bounds.empty() ? "" : " and ") + "(" + cycle_text(cycles[q]) + ")";
    }
  const RegionStats st = stats_of(m, whole);
  throw Error(ErrorCode::kPatchNotDisk,
              "patch " + std::to_string(std::min<int>(clash, static_cast<int>(p))) + " is not a disk on mesh " + net.name() +
                  ": patches " + join(members) + " are one region bounded by " + std::to_string(members.size()) +
                  " cycles of chains " + bounds + "; Euler characteristic " + std::to_string(st.chi()) + ", " +
                  std::to_string(members.size()) + " boundary cycles (" +
                  (st.chi() + static_cast<long>(members.size()) < 2 ? "a handle the net does not cut"
                   : genus_ == 0                                        ? "a hole"
                                                                        : "a hole, or a handle the net does not cut") + ")" +
                  w.disconnected,
              {{"patch", std::min<int>(clash, static_cast<int>(p))}, {"mesh", net.name()}, {"euler", st.chi()},
               {"boundaries", members.size()}});
}

void NetSession::check_patch_disks(const PatchFaces& w, int s) const {
  const MeshNet& net = *w.nets[s];
  const auto& cycles = w.cycles;
  for (size_t p = 0; p < cycles.size(); ++p) {
    const RegionStats st = stats_of(net.mesh(), w.faces[s][p]);
    if (st.chi() != 1)
      throw Error(ErrorCode::kPatchNotDisk,
                  "patch " + std::to_string(p) + " (" + cycle_text(cycles[p]) + ") is not a disk on mesh " + net.name() +
                      ": Euler characteristic " + std::to_string(st.chi()) + " with 1 boundary cycle (" +
                      (st.chi() < 1 ? "it contains a handle the net does not cut" : "it is not connected") + ")" + w.disconnected,
                  {{"patch", p}, {"mesh", net.name()}, {"euler", st.chi()}, {"boundaries", 1}});
  }
}

void NetSession::update_cache(const PatchFaces& w) {
  cache_.clear();
  for (size_t p = 0; p < w.cycles.size(); ++p) {
    CachedPatch cp;
    for (int d : w.cycles[p]) {
      cp.chains.push_back(dart_chain(d));
      cp.versions.push_back(chain_version_[static_cast<size_t>(dart_chain(d))]);
    }
    cp.faces_a = w.faces[0][p];
    cp.faces_b = w.faces[1][p];
    cache_[canonical(w.cycles[p])] = std::move(cp);
  }
}

Decomposition NetSession::assemble(PatchFaces& w, const std::vector<int>& ids) const {
  // Contiguous ids for live features and chains.
  Decomposition out;
  std::vector<int> fid(feature_alive_.size(), -1), cid(chain_alive_.size(), -1);
  for (size_t i = 0; i < feature_alive_.size(); ++i)
    if (feature_alive_[i]) {
      fid[i] = static_cast<int>(out.feature_a.size());
      out.feature_a.push_back(a_->features()[i]);
      out.feature_b.push_back(b_->features()[i]);
    }
  for (int c : ids) {
    cid[static_cast<size_t>(c)] = static_cast<int>(out.chains.size());
    Chain ch;
    ch.from = fid[static_cast<size_t>(a_->chain_ends(c).first)];
    ch.to = fid[static_cast<size_t>(a_->chain_ends(c).second)];
    ch.path_a = a_->path(c);
    ch.path_b = b_->path(c);
    out.chains.push_back(std::move(ch));
  }
  out.face_patch_a = w.labels[0];
  out.face_patch_b = w.labels[1];
  for (size_t p = 0; p < w.cycles.size(); ++p) {
    Patch pt;
    for (int d : w.cycles[p]) pt.sides.push_back({cid[static_cast<size_t>(dart_chain(d))], dart_reversed(d)});
    pt.faces_a = std::move(w.faces[0][p]);
    pt.faces_b = std::move(w.faces[1][p]);
    std::sort(pt.faces_a.begin(), pt.faces_a.end());
    std::sort(pt.faces_b.begin(), pt.faces_b.end());
    out.patches.push_back(std::move(pt));
  }
  for (size_t i = 0; i < feature_alive_.size(); ++i) {
    if (!feature_alive_[i]) continue;
    std::vector<int> r;
    for (int d : w.rot[i]) r.push_back(dart_of(cid[static_cast<size_t>(dart_chain(d))], dart_reversed(d)));
    out.rotation.push_back(r);
  }
  out.mesh_a = a_->mesh();
  out.mesh_b = b_->mesh();
  out.genus = genus_;
  out.warnings = warnings_;
  for (std::string& wn : patch_area_warnings(out)) out.warnings.push_back(std::move(wn));
  out.added_vertices_a = a_->added_vertices();
  out.added_vertices_b = b_->added_vertices();
  out.input_faces_a = a_->initial_faces();
  out.input_faces_b = b_->initial_faces();
  return out;
}

Decomposition NetSession::decomposition() {
  POLYMORPH_CHECK(have_target_, "decomposition() before route_all()");
  std::vector<int> ids;
  NetGraph g = live_graph(&ids);
  // Faces of the net (dart ids use the session's chain ids).
  PatchFaces w;
  w.all = graph();
  w.rot = a_->rotation();
  w.cycles = w.all.faces(w.rot);
  int ncomp = 0;
  g.components(&ncomp);
  w.disconnected = ncomp > 1 ? " (the net is not connected: it has " + std::to_string(ncomp) + " separate pieces)" : "";
  check_patch_cycles(w);
  // Flood-fill each patch on each mesh, reusing cached patches whose chains did not change.
  reuse_cached_patches(w);
  for (int s = 0; s < 2; ++s) {
    if (!flood_patches(w, s)) {
      // A reused patch was refined since it was cached (its new faces are unlabeled): redo all.
      cache_.clear();
      return decomposition();
    }
    check_patch_disks(w, s);
  }
  update_cache(w);
  return assemble(w, ids);
}

}  // namespace polymorph
