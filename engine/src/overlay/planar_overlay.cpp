// Overlay of the A and B triangulations of one polygon (see overlay.h for the method).

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <string>
#include <unordered_map>

#include "polymorph/overlay/overlay.h"
#include "polymorph/overlay/predicates.h"

namespace polymorph {
namespace {

using overlay::orient2d;
using overlay::orient2d_value;

// Where a point lies in a triangulation: on a vertex, inside an edge, inside a face; kCross is a
// proper crossing of the traced segment with an edge.
struct Loc {
  enum Kind : std::uint8_t { kNone, kVertex, kEdge, kFace, kCross };
  Kind kind = kNone;
  int id = -1;
  bool operator==(const Loc&) const = default;
};

// What a traced segment runs through between two consecutive points: a face, or along an edge
// (collinear overlap) walked from vertex `from`.
struct Medium {
  int face = -1;
  int edge = -1;
  int from = -1;
};

struct Trace {
  int edge = -1;  // traced edge of the other triangulation
  int from = -1;  // its first vertex
  std::vector<Loc> pts;
  std::vector<Medium> med;  // med[j] lies between pts[j] and pts[j + 1]
};

// All traces of one triangulation, stored flat: trace i has points pts[pts_off[i] ..
// pts_off[i + 1]) and media med[med_off[i] .. med_off[i + 1]).
struct Traces {
  std::vector<int> edge, from;
  std::vector<size_t> pts_off{0}, med_off{0};
  std::vector<Loc> pts;
  std::vector<Medium> med;
  size_t size() const { return edge.size(); }
  void append(const Trace& t) {
    edge.push_back(t.edge);
    from.push_back(t.from);
    pts.insert(pts.end(), t.pts.begin(), t.pts.end());
    med.insert(med.end(), t.med.begin(), t.med.end());
    pts_off.push_back(pts.size());
    med_off.push_back(med.size());
  }
};

// Open-addressing hash map from a 64-bit key (never ~0) to an int, for the hot lookups.
class FlatMap {
 public:
  explicit FlatMap(size_t expected) {
    size_t cap = 16;
    while (cap < 2 * expected) cap <<= 1;
    keys_.assign(cap, kEmpty);
    vals_.resize(cap);
    mask_ = cap - 1;
  }
  // The value of `key`, inserting `value` when absent; second: whether it was inserted.
  std::pair<int, bool> try_emplace(std::uint64_t key, int value) {
    if (2 * (size_ + 1) > keys_.size()) grow();
    for (size_t i = slot(key);; i = (i + 1) & mask_) {
      if (keys_[i] == key) return {vals_[i], false};
      if (keys_[i] == kEmpty) {
        keys_[i] = key;
        vals_[i] = value;
        ++size_;
        return {value, true};
      }
    }
  }

 private:
  static constexpr std::uint64_t kEmpty = ~std::uint64_t{0};
  size_t slot(std::uint64_t k) const {
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    return static_cast<size_t>(k) & mask_;
  }
  void grow() {
    std::vector<std::uint64_t> keys = std::move(keys_);
    std::vector<int> vals = std::move(vals_);
    keys_.assign(2 * keys.size(), kEmpty);
    vals_.assign(2 * keys.size(), 0);
    mask_ = keys_.size() - 1;
    size_ = 0;
    for (size_t i = 0; i < keys.size(); ++i)
      if (keys[i] != kEmpty) try_emplace(keys[i], vals[i]);
  }
  std::vector<std::uint64_t> keys_;
  std::vector<int> vals_;
  size_t mask_ = 0, size_ = 0;
};

std::uint64_t pair_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

// Parameter in [0, 1] along polygon side `ps` of chain parameter t.
double side_param(const PolygonSide& ps, double t) {
  const double len = ps.t1 - ps.t0;
  return ps.reversed ? (ps.t1 - t) / len : (t - ps.t0) / len;
}

// One input triangulation with edge and incidence tables.
struct Tri2 {
  std::string name;  // "patch 3 mesh A" for messages
  int n_vertices = 0;
  int n_sides = 0;
  std::vector<Vec2> uv;
  std::vector<std::array<int, 3>> tri;
  std::vector<std::array<int, 2>> ev;  // edge endpoints
  std::vector<std::array<int, 2>> ef;  // face left of ev[0]->ev[1], face right (-1: outside)
  std::vector<std::array<int, 3>> te;  // edge from corner k to corner k+1
  std::vector<int> vt_off, vt;         // incident triangles per vertex
  std::vector<int> ve_off, ve;         // incident edges per vertex
  std::vector<int> side;               // polygon side per boundary vertex (corner: the side it starts), else -1
  std::vector<double> s;               // position along that side, [0, 1)
  std::vector<double> t;               // chain parameter
  std::vector<char> corner;
  std::unordered_map<std::uint64_t, int> edge_of;

  int edge(int u, int w) const {
    auto it = edge_of.find(pair_key(u, w));
    return it == edge_of.end() ? -1 : it->second;
  }
  bool boundary_edge(int e) const { return ef[static_cast<size_t>(e)][1] < 0; }
  int left(int e, int from) const {
    const auto& E = ev[static_cast<size_t>(e)];
    return E[0] == from ? ef[static_cast<size_t>(e)][0] : ef[static_cast<size_t>(e)][1];
  }
  int right(int e, int from) const {
    const auto& E = ev[static_cast<size_t>(e)];
    return E[0] == from ? ef[static_cast<size_t>(e)][1] : ef[static_cast<size_t>(e)][0];
  }
  int other(int e, int v) const {
    const auto& E = ev[static_cast<size_t>(e)];
    return E[0] == v ? E[1] : E[0];
  }
  const Vec2& p(int v) const { return uv[static_cast<size_t>(v)]; }
};

// Chain parameters of an A and a B border vertex closer than this are one point.
constexpr double kBorderParamTolerance = 1e-9;

[[noreturn]] void fail(const std::string& msg) { throw Error(ErrorCode::kOverlayFailed, msg); }

// Rounds to a multiple of 2^-bits (bits 0: unchanged).
Vec2 snap(const Vec2& p, int bits) {
  if (bits <= 0) return p;
  return Vec2(std::ldexp(std::nearbyint(std::ldexp(p.x(), bits)), -bits),
              std::ldexp(std::nearbyint(std::ldexp(p.y(), bits)), -bits));
}

Vec2 snapped_side_point(const PatchMap& map, int sd, double s, bool is_corner, int snap_bits) {
  const size_t n_sides = map.corners.size();
  const Vec2 c0 = snap(map.corners[static_cast<size_t>(sd)], snap_bits);
  const Vec2 c1 = snap(map.corners[(static_cast<size_t>(sd) + 1) % n_sides], snap_bits);
  return is_corner ? c0 : snap(Vec2(c0 + s * (c1 - c0)), snap_bits);
}

Tri2 build_tri(const PatchMap& map, const MappedPatchSide& side, const char* which, int snap_bits) {
  Tri2 T;
  T.name = "patch " + std::to_string(map.patch) + " mesh " + which;
  const int n = static_cast<int>(side.uv.size());
  T.n_vertices = n;
  T.n_sides = static_cast<int>(map.corners.size());
  if (n < 3 || side.triangles.empty()) fail(T.name + ": empty triangulation");
  if (side.boundary.size() < 3 || side.boundary_side.size() != side.boundary.size() ||
      side.boundary_chain_t.size() != side.boundary.size())
    fail(T.name + ": boundary arrays have inconsistent sizes");
  const int n_sides = static_cast<int>(map.corners.size());
  if (n_sides < 3 || map.sides.size() != map.corners.size()) fail(T.name + ": polygon needs at least 3 corners and one side per corner");
  T.uv = side.uv;
  T.tri = side.triangles;
  T.side.assign(static_cast<size_t>(n), -1);
  T.s.assign(static_cast<size_t>(n), 0.0);
  T.t.assign(static_cast<size_t>(n), 0.0);
  T.corner.assign(static_cast<size_t>(n), 0);

  // Boundary: snap every boundary vertex onto its side by its chain parameter.
  const size_t nb = side.boundary.size();
  int prev_side = -1;
  double prev_s = -1.0;
  for (size_t k = 0; k < nb; ++k) {
    const int v = side.boundary[k];
    const int sd = side.boundary_side[k];
    if (v < 0 || v >= n) fail(T.name + ": boundary entry " + std::to_string(k) + " is not a vertex");
    if (sd < 0 || sd >= n_sides) fail(T.name + ": boundary entry " + std::to_string(k) + " has side " + std::to_string(sd));
    if (T.side[static_cast<size_t>(v)] >= 0) fail(T.name + ": vertex " + std::to_string(v) + " appears twice on the boundary");
    const bool is_corner = sd != prev_side;
    if (is_corner && sd != prev_side + 1) fail(T.name + ": boundary skips polygon side " + std::to_string(prev_side + 1));
    const double t = side.boundary_chain_t[k];
    const PolygonSide& ps = map.sides[static_cast<size_t>(sd)];
    double s = is_corner ? 0.0 : side_param(ps, t);
    if (!is_corner && !(s > prev_s && s < 1.0))
      fail(T.name + ": boundary vertex " + std::to_string(v) + " (entry " + std::to_string(k) + ") is out of order on side " +
           std::to_string(sd) + " (parameter " + std::to_string(t) + ")");
    const Vec2 snapped = snapped_side_point(map, sd, s, is_corner, snap_bits);
    if ((snapped - side.uv[static_cast<size_t>(v)]).norm() > 1e-6)
      fail(T.name + ": boundary vertex " + std::to_string(v) + " is not on polygon side " + std::to_string(sd) +
           " at its chain parameter");
    T.uv[static_cast<size_t>(v)] = snapped;
    T.side[static_cast<size_t>(v)] = sd;
    T.s[static_cast<size_t>(v)] = s;
    T.t[static_cast<size_t>(v)] = t;
    T.corner[static_cast<size_t>(v)] = is_corner ? 1 : 0;
    prev_side = sd;
    prev_s = s;
  }
  if (prev_side != n_sides - 1) fail(T.name + ": boundary does not visit every polygon side");
  if (snap_bits > 0)
    for (int v = 0; v < n; ++v)
      if (T.side[static_cast<size_t>(v)] < 0) T.uv[static_cast<size_t>(v)] = snap(T.uv[static_cast<size_t>(v)], snap_bits);

  // Edges.
  const size_t nt = T.tri.size();
  T.te.resize(nt);
  T.edge_of.reserve(nt * 2);
  for (size_t f = 0; f < nt; ++f) {
    const auto& tr = T.tri[f];
    for (int c : tr)
      if (c < 0 || c >= n) fail(T.name + ": triangle " + std::to_string(f) + " has an invalid vertex");
    for (int k = 0; k < 3; ++k) {
      const int u = tr[static_cast<size_t>(k)], w = tr[static_cast<size_t>((k + 1) % 3)];
      auto [it, inserted] = T.edge_of.try_emplace(pair_key(u, w), static_cast<int>(T.ev.size()));
      if (inserted) {
        T.ev.push_back({u, w});
        T.ef.push_back({static_cast<int>(f), -1});
      } else {
        auto& E = T.ev[static_cast<size_t>(it->second)];
        auto& F = T.ef[static_cast<size_t>(it->second)];
        if (E[0] != w || F[1] >= 0)
          fail(T.name + ": edge (" + std::to_string(u) + ", " + std::to_string(w) + ") of triangle " + std::to_string(f) +
               " is non-manifold or inconsistently oriented");
        F[1] = static_cast<int>(f);
      }
      T.te[f][static_cast<size_t>(k)] = it->second;
    }
  }
  size_t n_boundary_edges = 0;
  for (size_t e = 0; e < T.ev.size(); ++e) {
    if (T.ef[e][1] >= 0) continue;
    ++n_boundary_edges;
    if (T.side[static_cast<size_t>(T.ev[e][0])] < 0 || T.side[static_cast<size_t>(T.ev[e][1])] < 0)
      fail(T.name + ": edge (" + std::to_string(T.ev[e][0]) + ", " + std::to_string(T.ev[e][1]) +
           ") is on the border of the triangulation but its vertices are not on the polygon");
  }
  if (n_boundary_edges != nb) fail(T.name + ": the triangulation's border is not its boundary loop");
  for (size_t k = 0; k < nb; ++k) {
    const int u = side.boundary[k], w = side.boundary[(k + 1) % nb];
    const int e = T.edge(u, w);
    if (e < 0 || !T.boundary_edge(e) || T.ev[static_cast<size_t>(e)][0] != u)
      fail(T.name + ": boundary loop step " + std::to_string(u) + " -> " + std::to_string(w) +
           " is not a counter-clockwise border edge");
  }
  // Incidences (CSR).
  T.vt_off.assign(static_cast<size_t>(n) + 1, 0);
  for (const auto& tr : T.tri)
    for (int c : tr) ++T.vt_off[static_cast<size_t>(c) + 1];
  for (int v = 0; v < n; ++v) T.vt_off[static_cast<size_t>(v) + 1] += T.vt_off[static_cast<size_t>(v)];
  T.vt.resize(static_cast<size_t>(T.vt_off.back()));
  {
    std::vector<int> fill(T.vt_off.begin(), T.vt_off.end() - 1);
    for (size_t f = 0; f < nt; ++f)
      for (int c : T.tri[f]) T.vt[static_cast<size_t>(fill[static_cast<size_t>(c)]++)] = static_cast<int>(f);
  }
  T.ve_off.assign(static_cast<size_t>(n) + 1, 0);
  for (const auto& E : T.ev) {
    ++T.ve_off[static_cast<size_t>(E[0]) + 1];
    ++T.ve_off[static_cast<size_t>(E[1]) + 1];
  }
  for (int v = 0; v < n; ++v) T.ve_off[static_cast<size_t>(v) + 1] += T.ve_off[static_cast<size_t>(v)];
  T.ve.resize(static_cast<size_t>(T.ve_off.back()));
  {
    std::vector<int> fill(T.ve_off.begin(), T.ve_off.end() - 1);
    for (size_t e = 0; e < T.ev.size(); ++e)
      for (int c : T.ev[e]) T.ve[static_cast<size_t>(fill[static_cast<size_t>(c)]++)] = static_cast<int>(e);
  }
  for (int v = 0; v < n; ++v)
    if (T.vt_off[static_cast<size_t>(v)] == T.vt_off[static_cast<size_t>(v) + 1])
      fail(T.name + ": vertex " + std::to_string(v) + " is in no triangle");
  // Euler check: a disk has V - E + F = 1.
  if (static_cast<long>(n) - static_cast<long>(T.ev.size()) + static_cast<long>(nt) != 1)
    fail(T.name + ": the triangulation is not a disk");
  return T;
}

void check_triangles(const Tri2& T) {
  for (size_t f = 0; f < T.tri.size(); ++f) {
    const auto& tr = T.tri[f];
    if (orient2d(T.p(tr[0]), T.p(tr[1]), T.p(tr[2])) <= 0)
      fail(T.name + ": triangle " + std::to_string(f) + " is inverted or has zero area in the polygon");
  }
}

// With p, q, r collinear and q != p: does r lie on the ray from p through q (r != p)?
bool same_direction(const Vec2& p, const Vec2& q, const Vec2& r) {
  const int ax = q.x() != p.x() ? 0 : 1;
  if (r[ax] == p[ax]) return false;
  return (q[ax] > p[ax]) == (r[ax] > p[ax]);
}

// With p, w, q collinear and p != w: does q lie strictly between p and w?
bool strictly_between(const Vec2& p, const Vec2& w, const Vec2& q) {
  const int ax = w.x() != p.x() ? 0 : 1;
  const double lo = std::min(p[ax], w[ax]), hi = std::max(p[ax], w[ax]);
  return q[ax] > lo && q[ax] < hi;
}

// Straight walk of segment p -> q through T from location `start` of p. The walk ends at the
// location of q: `target` when q's location is known symbolically (a polygon-side point),
// else found with exact tests on q.
void walk(const Tri2& T, const Vec2& p, const Vec2& q, Loc start, Loc target, long& steps, Trace& tr) {
  tr.pts.clear();
  tr.med.clear();
  tr.pts.push_back(start);
  const bool symbolic = target.kind != Loc::kNone;
  const long max_steps = 4L * (static_cast<long>(T.tri.size()) + T.n_vertices) + 16;
  long local_steps = 0;
  enum { kAtVertex, kInFace } state;
  int cur = -1;

  auto lost = [&](const std::string& why) -> void {
    fail(T.name + ": walk of segment (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ") -> (" +
         std::to_string(q.x()) + ", " + std::to_string(q.y()) + ") " + why);
  };
  // Overlap along edge e from vertex v; returns true when the walk ended inside the edge.
  auto run_along = [&](int e, int v) -> bool {
    tr.med.push_back({-1, e, v});
    const int w = T.other(e, v);
    if (symbolic ? target == Loc{Loc::kEdge, e} : strictly_between(T.p(v), T.p(w), q)) {
      tr.pts.push_back({Loc::kEdge, e});
      return true;
    }
    tr.pts.push_back({Loc::kVertex, w});
    cur = w;
    return false;
  };

  if (start.kind == Loc::kFace) {
    state = kInFace;
    cur = start.id;
    tr.med.push_back({cur, -1, -1});
  } else if (start.kind == Loc::kVertex) {
    state = kAtVertex;
    cur = start.id;
  } else if (start.kind == Loc::kEdge) {
    const int e = start.id;
    const auto& E = T.ev[static_cast<size_t>(e)];
    int f;
    if (T.boundary_edge(e)) {
      f = T.ef[static_cast<size_t>(e)][0];
    } else {
      const int o = orient2d(T.p(E[0]), T.p(E[1]), q);
      if (o > 0) {
        f = T.ef[static_cast<size_t>(e)][0];
      } else if (o < 0) {
        f = T.ef[static_cast<size_t>(e)][1];
      } else {
        // Along the edge, toward the end q lies beyond: q is on the ray p -> E[1] iff it is on
        // the same side of p as E[1] along an axis the edge is not constant in.
        const int ax = T.p(E[1]).x() != T.p(E[0]).x() ? 0 : 1;
        const bool to_e1 = (q[ax] > p[ax]) == (T.p(E[1])[ax] > T.p(E[0])[ax]);
        const int w = to_e1 ? E[1] : E[0];
        const int v = to_e1 ? E[0] : E[1];
        tr.med.push_back({-1, e, v});
        if (symbolic ? target == Loc{Loc::kEdge, e} : strictly_between(p, T.p(w), q)) {
          tr.pts.push_back({Loc::kEdge, e});
          steps += 1;
          return;
        }
        tr.pts.push_back({Loc::kVertex, w});
        state = kAtVertex;
        cur = w;
        f = -1;
      }
    }
    if (f >= 0) {
      state = kInFace;
      cur = f;
      tr.med.push_back({f, -1, -1});
    }
  } else {
    lost("has no start location");
    return;
  }

  for (;;) {
    if (++local_steps > max_steps) lost("does not terminate");
    if (state == kAtVertex) {
      const int v = cur;
      if (symbolic ? target == Loc{Loc::kVertex, v} : q == T.p(v)) break;
      const Vec2& V = T.p(v);
      bool moved = false;
      for (int i = T.vt_off[static_cast<size_t>(v)]; i < T.vt_off[static_cast<size_t>(v) + 1] && !moved; ++i) {
        const int f = T.vt[static_cast<size_t>(i)];
        const auto& tri = T.tri[static_cast<size_t>(f)];
        const int k = tri[0] == v ? 0 : (tri[1] == v ? 1 : 2);
        const int v1 = tri[static_cast<size_t>((k + 1) % 3)], v2 = tri[static_cast<size_t>((k + 2) % 3)];
        const int o1 = orient2d(V, T.p(v1), q);
        const int o2 = orient2d(V, T.p(v2), q);
        if (o1 > 0 && o2 < 0) {
          state = kInFace;
          cur = f;
          tr.med.push_back({f, -1, -1});
          moved = true;
        } else if (o1 == 0 && same_direction(V, T.p(v1), q)) {
          if (run_along(T.te[static_cast<size_t>(f)][static_cast<size_t>(k)], v)) return;
          moved = true;
        } else if (o2 == 0 && same_direction(V, T.p(v2), q)) {
          if (run_along(T.te[static_cast<size_t>(f)][static_cast<size_t>((k + 2) % 3)], v)) return;
          moved = true;
        }
      }
      if (!moved) lost("leaves the polygon at vertex " + std::to_string(v));
      ++steps;
      continue;
    }
    // In face cur.
    const int f = cur;
    const auto& tri = T.tri[static_cast<size_t>(f)];
    ++steps;
    if (symbolic) {
      bool hit = false;
      if (target.kind == Loc::kFace) hit = target.id == f;
      if (target.kind == Loc::kVertex) hit = tri[0] == target.id || tri[1] == target.id || tri[2] == target.id;
      if (target.kind == Loc::kEdge) {
        const auto& E = T.te[static_cast<size_t>(f)];
        hit = E[0] == target.id || E[1] == target.id || E[2] == target.id;
      }
      if (hit) {
        tr.pts.push_back(target);
        return;
      }
    } else {
      std::array<int, 3> o{};
      for (int k = 0; k < 3; ++k)
        o[static_cast<size_t>(k)] = orient2d(T.p(tri[static_cast<size_t>(k)]), T.p(tri[static_cast<size_t>((k + 1) % 3)]), q);
      if (o[0] >= 0 && o[1] >= 0 && o[2] >= 0) {
        const int zeros = (o[0] == 0) + (o[1] == 0) + (o[2] == 0);
        if (zeros == 0) {
          tr.pts.push_back({Loc::kFace, f});
        } else if (zeros == 1) {
          const int k = o[0] == 0 ? 0 : (o[1] == 0 ? 1 : 2);
          tr.pts.push_back({Loc::kEdge, T.te[static_cast<size_t>(f)][static_cast<size_t>(k)]});
        } else {
          // Two edges vanish: q is their common corner.
          int k = 0;
          for (int j = 0; j < 3; ++j)
            if (o[static_cast<size_t>(j)] == 0 && o[static_cast<size_t>((j + 1) % 3)] == 0) k = (j + 1) % 3;
          tr.pts.push_back({Loc::kVertex, tri[static_cast<size_t>(k)]});
        }
        return;
      }
    }
    std::array<int, 3> sg{};
    for (int k = 0; k < 3; ++k) sg[static_cast<size_t>(k)] = orient2d(p, q, T.p(tri[static_cast<size_t>(k)]));
    bool moved = false;
    for (int k = 0; k < 3 && !moved; ++k) {
      const int s0 = sg[static_cast<size_t>(k)], s1 = sg[static_cast<size_t>((k + 1) % 3)], sm = sg[static_cast<size_t>((k + 2) % 3)];
      if (s0 < 0 && s1 > 0) {
        const int e = T.te[static_cast<size_t>(f)][static_cast<size_t>(k)];
        const auto& F = T.ef[static_cast<size_t>(e)];
        const int g = F[0] == f ? F[1] : F[0];
        if (g < 0) lost("leaves the polygon through edge (" + std::to_string(T.ev[static_cast<size_t>(e)][0]) + ", " +
                        std::to_string(T.ev[static_cast<size_t>(e)][1]) + ")");
        tr.pts.push_back({Loc::kCross, e});
        tr.med.push_back({g, -1, -1});
        cur = g;
        moved = true;
      } else if (s0 == 0 && sm < 0 && s1 > 0) {
        tr.pts.push_back({Loc::kVertex, tri[static_cast<size_t>(k)]});
        state = kAtVertex;
        cur = tri[static_cast<size_t>(k)];
        moved = true;
      }
    }
    if (!moved) {
      std::string info;
      for (int k = 0; k < 3; ++k) {
        const Vec2& x = T.p(tri[static_cast<size_t>(k)]);
        char buf[160];
        std::snprintf(buf, sizeof buf, " v%d(%.17g, %.17g) s=%d", tri[static_cast<size_t>(k)], x.x(), x.y(), sg[static_cast<size_t>(k)]);
        info += buf;
      }
      char buf[200];
      std::snprintf(buf, sizeof buf, " start kind %d id %d target kind %d id %d p (%.17g, %.17g) q (%.17g, %.17g)", start.kind, start.id,
                    target.kind, target.id, p.x(), p.y(), q.x(), q.y());
      lost("is lost in triangle " + std::to_string(f) + ":" + info + buf);
    }
  }
}

// A merged boundary point: an A vertex, a B vertex, or both, on polygon side `side`.
struct BoundaryPoint {
  int a = -1, b = -1;
  int side = -1;
  double s = 0, t = 0;
  bool corner = false;
};

// Merges the boundary loops of A and B by chain parameter, side by side.
// An A and a B vertex on one side whose chain parameters differ by at most `tol` are one point
// (the same tolerance in every patch beside the chain, so both see the same identification).
std::vector<BoundaryPoint> merge_boundaries(const PatchMap& map, const Tri2& A, const Tri2& B, double tol) {
  std::vector<BoundaryPoint> out;
  const auto& la = map.a.boundary;
  const auto& lb = map.b.boundary;
  size_t i = 0, j = 0;
  while (i < la.size() || j < lb.size()) {
    const int va = i < la.size() ? la[i] : -1;
    const int vb = j < lb.size() ? lb[j] : -1;
    const int sa = va >= 0 ? A.side[static_cast<size_t>(va)] : 1 << 30;
    const int sb = vb >= 0 ? B.side[static_cast<size_t>(vb)] : 1 << 30;
    BoundaryPoint bp;
    const bool ca = va >= 0 && A.corner[static_cast<size_t>(va)];
    const bool cb = vb >= 0 && B.corner[static_cast<size_t>(vb)];
    if (vb < 0 || (va >= 0 && sa < sb)) {
      if (ca) fail("patch " + std::to_string(map.patch) + ": polygon corner " + std::to_string(sa) + " is not a vertex of mesh B");
      bp = {va, -1, sa, A.s[static_cast<size_t>(va)], A.t[static_cast<size_t>(va)], false};
      ++i;
    } else if (va < 0 || sb < sa) {
      if (cb) fail("patch " + std::to_string(map.patch) + ": polygon corner " + std::to_string(sb) + " is not a vertex of mesh A");
      bp = {-1, vb, sb, B.s[static_cast<size_t>(vb)], B.t[static_cast<size_t>(vb)], false};
      ++j;
    } else if (ca || cb) {
      if (!(ca && cb)) fail("patch " + std::to_string(map.patch) + ": polygon corner " + std::to_string(sa) + " is not a vertex of both meshes");
      bp = {va, vb, sa, 0.0, A.t[static_cast<size_t>(va)], true};
      ++i;
      ++j;
    } else {
      const double ta = A.t[static_cast<size_t>(va)], tb = B.t[static_cast<size_t>(vb)];
      const double pa = A.s[static_cast<size_t>(va)], pb = B.s[static_cast<size_t>(vb)];
      if (std::abs(ta - tb) <= tol) {
        bp = {va, vb, sa, pa, ta, false};
        ++i;
        ++j;
      } else if (pa < pb) {
        bp = {va, -1, sa, pa, ta, false};
        ++i;
      } else {
        bp = {-1, vb, sb, pb, tb, false};
        ++j;
      }
    }
    out.push_back(bp);
  }
  return out;
}

// Supporting line of an edge piece: an A edge, a B edge or a polygon side.
struct Line {
  std::uint8_t type = 0;  // 0: A edge, 1: B edge, 2: polygon side
  int id = -1;
};

struct HalfPiece {
  int from = -1, to = -1;
  int fa = -1, fb = -1;  // the cell on its left
  Line line;
};

Vec3 edge_bary(const Tri2& T, int f, int e, int from, double lam) {
  // Weight (1 - lam) at `from`, lam at the edge's other end.
  const int to = T.other(e, from);
  Vec3 w = Vec3::Zero();
  const auto& tri = T.tri[static_cast<size_t>(f)];
  for (int k = 0; k < 3; ++k) {
    if (tri[static_cast<size_t>(k)] == from) w[k] = 1.0 - lam;
    if (tri[static_cast<size_t>(k)] == to) w[k] = lam;
  }
  return w;
}

Vec3 vertex_bary(const Tri2& T, int f, int v) {
  Vec3 w = Vec3::Zero();
  const auto& tri = T.tri[static_cast<size_t>(f)];
  for (int k = 0; k < 3; ++k)
    if (tri[static_cast<size_t>(k)] == v) w[k] = 1.0;
  return w;
}

Vec3 face_bary(const Tri2& T, int f, const Vec2& x) {
  const auto& tri = T.tri[static_cast<size_t>(f)];
  const Vec2 &p0 = T.p(tri[0]), &p1 = T.p(tri[1]), &p2 = T.p(tri[2]);
  const double area = orient2d_value(p0, p1, p2);
  Vec3 w(orient2d_value(x, p1, p2) / area, orient2d_value(p0, x, p2) / area, orient2d_value(p0, p1, x) / area);
  w = w.cwiseMax(0.0);
  const double sum = w.sum();
  return sum > 0 ? Vec3(w / sum) : Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3);
}

double project_param(const Vec2& a, const Vec2& b, const Vec2& x) {
  const Vec2 d = b - a;
  const double len2 = d.squaredNorm();
  return len2 > 0 ? std::clamp((x - a).dot(d) / len2, 0.0, 1.0) : 0.0;
}

bool collinear_lines(const Line& l1, const Line& l2, const Tri2& A, const Tri2& B) {
  if (l1.type == l2.type) return l1.id == l2.id;
  if (l1.type == 2 || l2.type == 2) return false;  // interior edges never run along a side
  const Line& la = l1.type == 0 ? l1 : l2;
  const Line& lb = l1.type == 0 ? l2 : l1;
  const auto& ea = A.ev[static_cast<size_t>(la.id)];
  const auto& eb = B.ev[static_cast<size_t>(lb.id)];
  return orient2d(A.p(ea[0]), A.p(ea[1]), B.p(eb[0])) == 0 && orient2d(A.p(ea[0]), A.p(ea[1]), B.p(eb[1])) == 0;
}

// Reused buffers of triangulate_cell.
struct CellScratch {
  std::vector<int> nxt, prv;
};

// Triangulates a convex cell given as a vertex cycle with side membership masks (bit s: the
// vertex lies on side s of the cell). Three cell vertices are collinear exactly when they share
// a side, so an ear is acceptable when its corners share no side and the rest of the polygon
// does not collapse onto one side. Among acceptable ears the best-shaped one is cut.
// `where` gives the cell's name for messages.
template <class Where>
void triangulate_cell(const std::vector<int>& cyc, const std::vector<std::uint64_t>& mask,
                      const std::vector<PlanarVertex>& verts, std::vector<std::array<int, 3>>& out, CellScratch& scratch,
                      const Where& where) {
  const int n0 = static_cast<int>(cyc.size());
  if (n0 == 3) {
    if (mask[0] & mask[1] & mask[2]) fail(where() + ": a cell collapsed to a segment");
    out.push_back({cyc[2], cyc[0], cyc[1]});  // the rotation the general case ends with
    return;
  }
  std::vector<int>& nxt = scratch.nxt;
  std::vector<int>& prv = scratch.prv;
  nxt.resize(static_cast<size_t>(n0));
  prv.resize(static_cast<size_t>(n0));
  for (int i = 0; i < n0; ++i) {
    nxt[static_cast<size_t>(i)] = (i + 1) % n0;
    prv[static_cast<size_t>(i)] = (i + n0 - 1) % n0;
  }
  std::array<int, 64> cnt{};
  std::uint64_t used = 0;  // sides with at least one vertex
  for (int i = 0; i < n0; ++i) {
    used |= mask[static_cast<size_t>(i)];
    for (std::uint64_t b = mask[static_cast<size_t>(i)]; b; b &= b - 1) ++cnt[static_cast<size_t>(std::countr_zero(b))];
  }
  auto quality = [&](int i, int j, int k) {
    const Vec2& a = verts[static_cast<size_t>(cyc[static_cast<size_t>(i)])].uv;
    const Vec2& b = verts[static_cast<size_t>(cyc[static_cast<size_t>(j)])].uv;
    const Vec2& c = verts[static_cast<size_t>(cyc[static_cast<size_t>(k)])].uv;
    const double area = orient2d_value(a, b, c);
    const double l2 = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
    return l2 > 0 ? area / l2 : -1.0;
  };
  int n = n0;
  int head = 0;
  while (n > 3) {
    // Sides holding n - 1 or more of the n vertices: cutting a vertex that is not on such a
    // side would leave the rest on one line.
    std::uint64_t heavy = 0, full = 0;
    for (std::uint64_t b = used; b; b &= b - 1) {
      const int sd = std::countr_zero(b);
      if (cnt[static_cast<size_t>(sd)] >= n) full |= std::uint64_t{1} << sd;
      else if (cnt[static_cast<size_t>(sd)] == n - 1) heavy |= std::uint64_t{1} << sd;
    }
    int best = -1;
    double best_q = -1e300;
    int i = head;
    for (int step = 0; step < n; ++step, i = nxt[static_cast<size_t>(i)]) {
      const int u = prv[static_cast<size_t>(i)], w = nxt[static_cast<size_t>(i)];
      const std::uint64_t mi = mask[static_cast<size_t>(i)];
      if (mask[static_cast<size_t>(u)] & mi & mask[static_cast<size_t>(w)]) continue;
      // After removing i a side keeps cnt - [i on it] >= n - 1 vertices: a full side always, a
      // heavy side unless i is on it.
      if (full || (heavy & ~mi)) continue;
      const double q = quality(u, i, w);
      if (q > best_q) {
        best_q = q;
        best = i;
      }
    }
    if (best < 0) fail(where() + ": no valid triangulation of a cell with " + std::to_string(n0) + " corners");
    const int u = prv[static_cast<size_t>(best)], w = nxt[static_cast<size_t>(best)];
    out.push_back({cyc[static_cast<size_t>(u)], cyc[static_cast<size_t>(best)], cyc[static_cast<size_t>(w)]});
    for (std::uint64_t b = mask[static_cast<size_t>(best)]; b; b &= b - 1) --cnt[static_cast<size_t>(std::countr_zero(b))];
    nxt[static_cast<size_t>(u)] = w;
    prv[static_cast<size_t>(w)] = u;
    head = u;
    --n;
  }
  const int u = prv[static_cast<size_t>(head)], w = nxt[static_cast<size_t>(head)];
  if (mask[static_cast<size_t>(u)] & mask[static_cast<size_t>(head)] & mask[static_cast<size_t>(w)])
    fail(where() + ": a cell collapsed to a segment");
  out.push_back({cyc[static_cast<size_t>(u)], cyc[static_cast<size_t>(head)], cyc[static_cast<size_t>(w)]});
}

// Do boundary vertices u and w lie on one polygon side (a corner ends the previous side too)?
bool on_common_side(const Tri2& S, int u, int w) {
  const int su = S.side[static_cast<size_t>(u)], sw = S.side[static_cast<size_t>(w)];
  const int n = S.n_sides;
  if (su == sw) return true;
  if (S.corner[static_cast<size_t>(w)] && (sw + n - 1) % n == su) return true;
  if (S.corner[static_cast<size_t>(u)] && (su + n - 1) % n == sw) return true;
  return false;
}

// Locates every vertex of S in T and traces every interior edge of S through T, in breadth-first
// order from the (symbolically located) boundary.
Traces trace_all(const Tri2& S, const Tri2& T, std::vector<Loc>& loc, long& steps) {
  Traces traces;
  traces.edge.reserve(S.ev.size());
  traces.from.reserve(S.ev.size());
  traces.pts_off.reserve(S.ev.size() + 1);
  traces.med_off.reserve(S.ev.size() + 1);
  traces.pts.reserve(3 * S.ev.size());
  traces.med.reserve(2 * S.ev.size());
  Trace tr;
  std::vector<char> done(S.ev.size(), 0);
  std::deque<int> queue;
  for (int v = 0; v < S.n_vertices; ++v)
    if (S.side[static_cast<size_t>(v)] >= 0) queue.push_back(v);
  while (!queue.empty()) {
    const int u = queue.front();
    queue.pop_front();
    for (int i = S.ve_off[static_cast<size_t>(u)]; i < S.ve_off[static_cast<size_t>(u) + 1]; ++i) {
      const int e = S.ve[static_cast<size_t>(i)];
      if (done[static_cast<size_t>(e)] || S.boundary_edge(e)) continue;
      done[static_cast<size_t>(e)] = 1;
      const int w = S.other(e, u);
      const bool w_boundary = S.side[static_cast<size_t>(w)] >= 0;
      if (w_boundary && S.side[static_cast<size_t>(u)] >= 0 && on_common_side(S, u, w))
        fail(S.name + ": interior edge (" + std::to_string(u) + ", " + std::to_string(w) +
             ") joins two points of one polygon side (the mapping must split it)");
      walk(T, S.p(u), S.p(w), loc[static_cast<size_t>(u)], w_boundary ? loc[static_cast<size_t>(w)] : Loc{}, steps, tr);
      tr.edge = e;
      tr.from = u;
      const Loc end = tr.pts.back();
      if (loc[static_cast<size_t>(w)].kind == Loc::kNone) {
        const bool on_border = (end.kind == Loc::kVertex && T.side[static_cast<size_t>(end.id)] >= 0) ||
                               (end.kind == Loc::kEdge && T.boundary_edge(end.id));
        if (on_border)
          fail(S.name + ": interior vertex " + std::to_string(w) + " lies on the polygon border of the other mesh");
        loc[static_cast<size_t>(w)] = end;
        queue.push_back(w);
      } else if (!(loc[static_cast<size_t>(w)] == end)) {
        fail(S.name + ": vertex " + std::to_string(w) + " is located inconsistently by two of its edges");
      }
      traces.append(tr);
    }
  }
  for (int v = 0; v < S.n_vertices; ++v)
    if (loc[static_cast<size_t>(v)].kind == Loc::kNone)
      fail(S.name + ": vertex " + std::to_string(v) + " is not connected to the boundary");
  return traces;
}

}  // namespace

namespace {
PlanarOverlay overlay_snapped(const PatchMap& map, int bits);
}  // namespace

Vec2 side_point(const PatchMap& map, int side, double t) {
  const size_t n = map.corners.size();
  const auto& ps = map.sides[static_cast<size_t>(side)];
  const Vec2& c0 = map.corners[static_cast<size_t>(side)];
  const Vec2& c1 = map.corners[(static_cast<size_t>(side) + 1) % n];
  const double s = side_param(ps, t);
  return s == 0.0 ? c0 : Vec2(c0 + s * (c1 - c0));
}

Vec2 overlay_border_point(const PatchMap& map, int side, double t, bool corner, int snap_bits) {
  return snapped_side_point(map, side, corner ? 0.0 : side_param(map.sides[static_cast<size_t>(side)], t), corner,
                            std::clamp(snap_bits, 0, 60));
}

PlanarOverlay overlay_patch(const PatchMap& map, const OverlayOptions& opt) {
  // All points go onto the snapping grid; when that breaks an input triangle or the overlay,
  // a finer grid is tried, and the unsnapped input last (where genuine errors are reported).
  int bits = std::clamp(opt.snap_bits, 0, 60);
  for (;;) {
    try {
      return overlay_snapped(map, bits);
    } catch (const Error& e) {
      if (std::getenv("POLYMORPH_OVERLAY_DEBUG")) std::fprintf(stderr, "overlay snap %d: %s\n", bits, e.what());
      if (bits == 0) throw;
      bits = bits >= 50 ? 0 : bits + 10;
    }
  }
}

namespace {

PlanarOverlay overlay_snapped(const PatchMap& map, int bits) {
  const Tri2 A = build_tri(map, map.a, "A", bits);
  Tri2 B = build_tri(map, map.b, "B", bits);
  const std::string where = "patch " + std::to_string(map.patch);
  PlanarOverlay out;
  out.patch = map.patch;
  out.stats.snap_bits = bits;
  out.edges_a = A.ev;
  out.edges_b = B.ev;

  // 1. Boundary: merge by chain parameter; symbolic locations of boundary vertices. Identified
  // border vertices take A's parameter and position on B too, so that the predicates see one
  // point. The unsnapped last resort identifies equal parameters only.
  const std::vector<BoundaryPoint> bpts = merge_boundaries(map, A, B, bits > 0 ? kBorderParamTolerance : 0.0);
  for (const BoundaryPoint& bp : bpts)
    if (bp.a >= 0 && bp.b >= 0) {
      B.uv[static_cast<size_t>(bp.b)] = A.uv[static_cast<size_t>(bp.a)];
      B.s[static_cast<size_t>(bp.b)] = A.s[static_cast<size_t>(bp.a)];
      B.t[static_cast<size_t>(bp.b)] = A.t[static_cast<size_t>(bp.a)];
    }
  {
    double prev = -1.0;
    int prev_side = -1;
    for (int v : map.b.boundary) {
      const int sd = B.side[static_cast<size_t>(v)];
      if (sd == prev_side && !(B.s[static_cast<size_t>(v)] > prev)) fail(B.name + ": border vertices collapse on side " + std::to_string(sd));
      prev = B.s[static_cast<size_t>(v)];
      prev_side = sd;
    }
  }
  check_triangles(A);
  check_triangles(B);
  std::vector<Loc> loc_b_of_a(static_cast<size_t>(A.n_vertices)), loc_a_of_b(static_cast<size_t>(B.n_vertices));
  std::vector<double> lam_b_of_a(static_cast<size_t>(A.n_vertices), 0.0), lam_a_of_b(static_cast<size_t>(B.n_vertices), 0.0);
  std::vector<int> from_b_of_a(static_cast<size_t>(A.n_vertices), -1), from_a_of_b(static_cast<size_t>(B.n_vertices), -1);
  // Boundary edge containing each piece [bpts[k], bpts[k+1]] on each mesh.
  const size_t m = bpts.size();
  std::vector<int> piece_ea(m), piece_eb(m);
  {
    // Last A / B vertex at or before each point (cyclically; point 0 is corner 0 on both).
    int last_a = bpts[0].a, last_b = bpts[0].b;
    std::vector<int> prev_a(m), prev_b(m), next_a(m), next_b(m);
    for (size_t k = 0; k < m; ++k) {
      if (bpts[k].a >= 0) last_a = bpts[k].a;
      if (bpts[k].b >= 0) last_b = bpts[k].b;
      prev_a[k] = last_a;
      prev_b[k] = last_b;
    }
    int nxt_a = bpts[0].a, nxt_b = bpts[0].b;
    for (size_t k = m; k-- > 0;) {
      next_a[k] = nxt_a;
      next_b[k] = nxt_b;
      if (bpts[k].a >= 0) nxt_a = bpts[k].a;
      if (bpts[k].b >= 0) nxt_b = bpts[k].b;
    }
    // next_x[k]: first vertex strictly after point k.
    auto end_s = [&](const Tri2& T, int v, int side) {  // position of v on `side` (1 for the next corner)
      return T.side[static_cast<size_t>(v)] == side ? T.s[static_cast<size_t>(v)] : 1.0;
    };
    for (size_t k = 0; k < m; ++k) {
      const BoundaryPoint& bp = bpts[k];
      const int ea = A.edge(prev_a[k], next_a[k]);
      const int eb = B.edge(prev_b[k], next_b[k]);
      if (ea < 0 || eb < 0) fail(where + ": boundary merge found no border edge at side " + std::to_string(bp.side));
      piece_ea[k] = bp.a >= 0 ? A.edge(bp.a, next_a[k]) : ea;
      piece_eb[k] = bp.b >= 0 ? B.edge(bp.b, next_b[k]) : eb;
      if (bp.a >= 0 && bp.b >= 0) {
        loc_b_of_a[static_cast<size_t>(bp.a)] = {Loc::kVertex, bp.b};
        loc_a_of_b[static_cast<size_t>(bp.b)] = {Loc::kVertex, bp.a};
      } else if (bp.a >= 0) {
        const int u = prev_b[k], w = next_b[k];
        const double su = B.s[static_cast<size_t>(u)], sw = end_s(B, w, bp.side);
        loc_b_of_a[static_cast<size_t>(bp.a)] = {Loc::kEdge, eb};
        lam_b_of_a[static_cast<size_t>(bp.a)] = (bp.s - su) / (sw - su);
        from_b_of_a[static_cast<size_t>(bp.a)] = u;
      } else {
        const int u = prev_a[k], w = next_a[k];
        const double su = A.s[static_cast<size_t>(u)], sw = end_s(A, w, bp.side);
        loc_a_of_b[static_cast<size_t>(bp.b)] = {Loc::kEdge, ea};
        lam_a_of_b[static_cast<size_t>(bp.b)] = (bp.s - su) / (sw - su);
        from_a_of_b[static_cast<size_t>(bp.b)] = u;
      }
    }
  }

  // 2. Locate interior vertices and trace interior edges, each mesh through the other.
  const Traces traces_a = trace_all(A, B, loc_b_of_a, out.stats.walk_steps);
  const Traces traces_b = trace_all(B, A, loc_a_of_b, out.stats.walk_steps);

  // 3. Overlay vertices: A vertices, B vertices not on an A vertex, crossings.
  std::vector<PlanarVertex>& V = out.vertices;
  V.reserve(static_cast<size_t>(A.n_vertices + B.n_vertices));
  std::vector<int> id_a(static_cast<size_t>(A.n_vertices)), id_b(static_cast<size_t>(B.n_vertices));
  for (int i = 0; i < A.n_vertices; ++i) {
    id_a[static_cast<size_t>(i)] = static_cast<int>(V.size());
    V.emplace_back();
  }
  for (int j = 0; j < B.n_vertices; ++j) {
    const Loc& l = loc_a_of_b[static_cast<size_t>(j)];
    if (l.kind == Loc::kVertex) {
      id_b[static_cast<size_t>(j)] = id_a[static_cast<size_t>(l.id)];
    } else {
      id_b[static_cast<size_t>(j)] = static_cast<int>(V.size());
      V.emplace_back();
    }
  }
  size_t n_cross = 0;  // every crossing is a proper crossing point of exactly one A trace
  for (const Loc& l : traces_a.pts) n_cross += l.kind == Loc::kCross;
  FlatMap crossing_of(n_cross);
  std::vector<std::array<int, 2>> crossing_edges;  // (A edge, B edge) per crossing, in creation order
  std::vector<int> crossing_refs;
  const int first_crossing = static_cast<int>(V.size());
  auto crossing = [&](int ea, int eb) {
    const std::uint64_t key = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(ea)) << 32) | static_cast<std::uint32_t>(eb);
    const auto [id, inserted] = crossing_of.try_emplace(key, first_crossing + static_cast<int>(crossing_edges.size()));
    if (inserted) {
      crossing_edges.push_back({ea, eb});
      crossing_refs.push_back(0);
    }
    ++crossing_refs[static_cast<size_t>(id - first_crossing)];
    return id;
  };

  // 4. Directed edge pieces, each with the cell on its left.
  std::vector<HalfPiece> pieces;
  pieces.reserve(2 * (traces_a.med.size() + traces_b.med.size()) + bpts.size());
  std::vector<int> ids;
  auto emit_traces = [&](const Traces& traces, const Tri2& S, const Tri2& T, bool s_is_a) {
    const auto& id_s = s_is_a ? id_a : id_b;
    const auto& id_t = s_is_a ? id_b : id_a;
    const auto& loc_t_of_s = s_is_a ? loc_a_of_b : loc_b_of_a;  // locations of T's vertices in S
    for (size_t ti = 0; ti < traces.size(); ++ti) {
      const int e = traces.edge[ti];
      const int u = traces.from[ti], w = S.other(e, u);
      const int ls = S.left(e, u), rs = S.right(e, u);
      const Loc* pts = traces.pts.data() + traces.pts_off[ti];
      const size_t n_pts = traces.pts_off[ti + 1] - traces.pts_off[ti];
      const Medium* med = traces.med.data() + traces.med_off[ti];
      const size_t n_med = traces.med_off[ti + 1] - traces.med_off[ti];
      ids.resize(n_pts);
      for (size_t j = 0; j < n_pts; ++j) {
        const Loc& l = pts[j];
        if (j == 0) {
          ids[j] = id_s[static_cast<size_t>(u)];
        } else if (j + 1 == n_pts) {
          ids[j] = id_s[static_cast<size_t>(w)];
        } else if (l.kind == Loc::kVertex) {
          // A vertex of T strictly inside edge e of S.
          if (!(loc_t_of_s[static_cast<size_t>(l.id)] == Loc{Loc::kEdge, e}))
            fail(S.name + ": edge " + std::to_string(e) + " passes a vertex located elsewhere");
          ids[j] = id_t[static_cast<size_t>(l.id)];
        } else if (l.kind == Loc::kCross) {
          ids[j] = s_is_a ? crossing(e, l.id) : crossing(l.id, e);
        } else {
          fail(S.name + ": edge " + std::to_string(e) + " trace has an unexpected inner point");
        }
      }
      if (n_med + 1 != n_pts) fail(S.name + ": edge " + std::to_string(e) + " trace has inconsistent pieces");
      for (size_t j = 0; j < n_med; ++j) {
        const Medium& md = med[j];
        const int x = ids[j], y = ids[j + 1];
        if (x == y) fail(S.name + ": edge " + std::to_string(e) + " trace has a zero-length piece");
        const Line line{static_cast<std::uint8_t>(s_is_a ? 0 : 1), e};
        if (md.face >= 0) {
          const int ft = md.face;
          if (s_is_a) {
            pieces.push_back({x, y, ls, ft, line});
            pieces.push_back({y, x, rs, ft, line});
          } else {
            pieces.push_back({x, y, ft, ls, line});
            pieces.push_back({y, x, ft, rs, line});
          }
        } else if (s_is_a) {
          // Overlap with T edge md.edge: emitted once, from the A side, with both labels.
          const int lt = T.left(md.edge, md.from), rt = T.right(md.edge, md.from);
          pieces.push_back({x, y, ls, lt, line});
          pieces.push_back({y, x, rs, rt, line});
          ++out.stats.overlapping_pieces;
        }
      }
    }
  };
  emit_traces(traces_a, A, B, true);
  emit_traces(traces_b, B, A, false);
  for (size_t k = 0; k < m; ++k) {
    const BoundaryPoint& p0 = bpts[k];
    const BoundaryPoint& p1 = bpts[(k + 1) % m];
    const int x = p0.a >= 0 ? id_a[static_cast<size_t>(p0.a)] : id_b[static_cast<size_t>(p0.b)];
    const int y = p1.a >= 0 ? id_a[static_cast<size_t>(p1.a)] : id_b[static_cast<size_t>(p1.b)];
    const int fa = A.ef[static_cast<size_t>(piece_ea[k])][0], fb = B.ef[static_cast<size_t>(piece_eb[k])][0];
    pieces.push_back({x, y, fa, fb, Line{2, p0.side}});
  }
  for (size_t c = 0; c < crossing_refs.size(); ++c)
    if (crossing_refs[c] != 2)
      fail(where + ": crossing of A edge " + std::to_string(crossing_edges[c][0]) + " and B edge " +
           std::to_string(crossing_edges[c][1]) + " was found by only one of the two walks");
  V.resize(static_cast<size_t>(first_crossing) + crossing_edges.size());

  // 5. Vertex records.
  auto fill_a_side = [&](PlanarVertex& pv, int i) {  // pv is A vertex i
    pv.a = i;
    pv.a_tri = A.vt[static_cast<size_t>(A.vt_off[static_cast<size_t>(i)])];
    pv.a_bary = vertex_bary(A, pv.a_tri, i);
  };
  auto fill_b_side = [&](PlanarVertex& pv, int j) {
    pv.b = j;
    pv.b_tri = B.vt[static_cast<size_t>(B.vt_off[static_cast<size_t>(j)])];
    pv.b_bary = vertex_bary(B, pv.b_tri, j);
  };
  for (int i = 0; i < A.n_vertices; ++i) {
    PlanarVertex& pv = V[static_cast<size_t>(id_a[static_cast<size_t>(i)])];
    fill_a_side(pv, i);
    pv.uv = A.p(i);
    pv.side = A.side[static_cast<size_t>(i)];
    pv.t = A.t[static_cast<size_t>(i)];
    pv.corner = A.corner[static_cast<size_t>(i)] != 0;
    const Loc& l = loc_b_of_a[static_cast<size_t>(i)];
    if (l.kind == Loc::kVertex) {
      pv.origin = MergedOrigin::kVertexAB;
      fill_b_side(pv, l.id);
      ++out.stats.identical_vertices;
    } else if (l.kind == Loc::kEdge) {
      pv.origin = MergedOrigin::kVertexAOnEdgeB;
      pv.b_edge = l.id;
      pv.b_tri = B.ef[static_cast<size_t>(l.id)][0];
      int from = from_b_of_a[static_cast<size_t>(i)];
      double lam = lam_b_of_a[static_cast<size_t>(i)];
      if (from < 0) {
        from = B.ev[static_cast<size_t>(l.id)][0];
        lam = project_param(B.p(from), B.p(B.ev[static_cast<size_t>(l.id)][1]), pv.uv);
      }
      pv.b_bary = edge_bary(B, pv.b_tri, l.id, from, lam);
      ++out.stats.a_on_b_edges;
    } else {
      pv.origin = MergedOrigin::kVertexA;
      pv.b_tri = l.id;
      pv.b_bary = face_bary(B, l.id, pv.uv);
    }
  }
  for (int j = 0; j < B.n_vertices; ++j) {
    const Loc& l = loc_a_of_b[static_cast<size_t>(j)];
    if (l.kind == Loc::kVertex) continue;
    PlanarVertex& pv = V[static_cast<size_t>(id_b[static_cast<size_t>(j)])];
    fill_b_side(pv, j);
    pv.uv = B.p(j);
    pv.side = B.side[static_cast<size_t>(j)];
    pv.t = B.t[static_cast<size_t>(j)];
    pv.corner = false;
    if (l.kind == Loc::kEdge) {
      pv.origin = MergedOrigin::kVertexBOnEdgeA;
      pv.a_edge = l.id;
      pv.a_tri = A.ef[static_cast<size_t>(l.id)][0];
      int from = from_a_of_b[static_cast<size_t>(j)];
      double lam = lam_a_of_b[static_cast<size_t>(j)];
      if (from < 0) {
        from = A.ev[static_cast<size_t>(l.id)][0];
        lam = project_param(A.p(from), A.p(A.ev[static_cast<size_t>(l.id)][1]), pv.uv);
      }
      pv.a_bary = edge_bary(A, pv.a_tri, l.id, from, lam);
      ++out.stats.b_on_a_edges;
    } else {
      pv.origin = MergedOrigin::kVertexB;
      pv.a_tri = l.id;
      pv.a_bary = face_bary(A, l.id, pv.uv);
    }
  }
  for (size_t c = 0; c < crossing_edges.size(); ++c) {
    PlanarVertex& pv = V[static_cast<size_t>(first_crossing) + c];
    const int ea = crossing_edges[c][0], eb = crossing_edges[c][1];
    const auto& EA = A.ev[static_cast<size_t>(ea)];
    const auto& EB = B.ev[static_cast<size_t>(eb)];
    const Vec2 &a0 = A.p(EA[0]), &a1 = A.p(EA[1]), &b0 = B.p(EB[0]), &b1 = B.p(EB[1]);
    // The point from A's parameter, then its projection on B's edge: for nearly parallel
    // edges the position along them is ill-conditioned, but the two stay within round-off of
    // one point.
    const double d0 = orient2d_value(b0, b1, a0), d1 = orient2d_value(b0, b1, a1);
    const double sa = std::clamp(d0 / (d0 - d1), 0.0, 1.0);
    const double sb = project_param(b0, b1, Vec2(a0 + sa * (a1 - a0)));
    pv.origin = MergedOrigin::kEdgeCrossing;
    pv.a_edge = ea;
    pv.b_edge = eb;
    pv.uv = a0 + sa * (a1 - a0);
    pv.a_tri = A.ef[static_cast<size_t>(ea)][0];
    pv.a_bary = edge_bary(A, pv.a_tri, ea, EA[0], sa);
    pv.b_tri = B.ef[static_cast<size_t>(eb)][0];
    pv.b_bary = edge_bary(B, pv.b_tri, eb, EB[0], sb);
  }
  out.stats.crossings = static_cast<int>(crossing_edges.size());

  // 6. Cells: group pieces by (A face, B face), chain each group into its boundary cycle.
  // Order: by A face (counting sort), then by (B face, first vertex) within each A face.
  const size_t np = pieces.size();
  const size_t nfa = A.tri.size();
  for (const HalfPiece& h : pieces)
    if (h.fa < -1 || h.fa >= static_cast<int>(nfa) || h.fb < -1 || h.fb >= static_cast<int>(B.tri.size()) || h.from < 0)
      fail(where + ": an edge piece names a face or vertex out of range");
  std::vector<int> order(np);
  std::vector<std::uint64_t> sub(np);  // (B face + 1, from) of each piece
  {
    std::vector<size_t> start(nfa + 2, 0);
    for (const HalfPiece& h : pieces) ++start[static_cast<size_t>(h.fa + 1) + 1];
    for (size_t k = 0; k + 1 < start.size(); ++k) start[k + 1] += start[k];
    std::vector<size_t> fill(start.begin(), start.end() - 1);
    for (size_t i = 0; i < np; ++i) order[fill[static_cast<size_t>(pieces[i].fa + 1)]++] = static_cast<int>(i);
    for (size_t i = 0; i < np; ++i)
      sub[i] = static_cast<std::uint64_t>(pieces[i].fb + 1) << 32 | static_cast<std::uint32_t>(pieces[i].from);
    for (size_t k = 0; k + 1 < start.size(); ++k)
      std::sort(order.begin() + static_cast<std::ptrdiff_t>(start[k]), order.begin() + static_cast<std::ptrdiff_t>(start[k + 1]),
                [&](int x, int y) { return sub[static_cast<size_t>(x)] < sub[static_cast<size_t>(y)]; });
  }
  auto same_cell = [&](int x, int y) {
    return pieces[static_cast<size_t>(x)].fa == pieces[static_cast<size_t>(y)].fa && pieces[static_cast<size_t>(x)].fb == pieces[static_cast<size_t>(y)].fb;
  };
  std::vector<int> cyc;
  std::vector<Line> lines;
  std::vector<std::uint64_t> mask;
  std::vector<char> flat;
  CellScratch scratch;
  out.triangles.reserve(np);
  for (size_t g0 = 0; g0 < order.size();) {
    size_t g1 = g0;
    while (g1 < order.size() && same_cell(order[g0], order[g1])) ++g1;
    const HalfPiece& first = pieces[static_cast<size_t>(order[g0])];
    const auto cell_name = [&] {
      return where + " cell (A triangle " + std::to_string(first.fa) + ", B triangle " + std::to_string(first.fb) + ")";
    };
    const size_t n = g1 - g0;
    if (first.fa < 0 || first.fb < 0) fail(cell_name() + ": an edge piece has the outside on its left");
    if (n < 3) fail(cell_name() + ": has fewer than 3 sides");
    auto find_from = [&](int v) -> int {
      size_t lo = g0, hi = g1;
      while (lo < hi) {
        const size_t mid = (lo + hi) / 2;
        if (pieces[static_cast<size_t>(order[mid])].from < v) lo = mid + 1; else hi = mid;
      }
      if (lo < g1 && pieces[static_cast<size_t>(order[lo])].from == v) {
        if (lo + 1 < g1 && pieces[static_cast<size_t>(order[lo + 1])].from == v) return -2;
        return order[lo];
      }
      return -1;
    };
    cyc.clear();
    lines.clear();
    int h = order[g0];
    for (size_t k = 0; k < n; ++k) {
      const HalfPiece& hp = pieces[static_cast<size_t>(h)];
      cyc.push_back(hp.from);
      lines.push_back(hp.line);
      const int nh = find_from(hp.to);
      if (nh < 0) fail(cell_name() + ": its border is not a simple cycle");
      h = nh;
    }
    if (h != order[g0]) fail(cell_name() + ": its border is not one cycle");
    // Side membership: a vertex starts a new side unless its two pieces are collinear.
    flat.assign(n, 0);
    int n_corners = 0;
    for (size_t k = 0; k < n; ++k) {
      flat[k] = collinear_lines(lines[(k + n - 1) % n], lines[k], A, B) ? 1 : 0;
      if (!flat[k]) ++n_corners;
    }
    if (n_corners < 3) fail(cell_name() + ": has fewer than 3 corners");
    if (n_corners > 64) fail(cell_name() + ": has more than 64 sides");
    mask.assign(n, 0);
    size_t c0 = 0;
    while (flat[c0]) ++c0;
    int sid = -1;
    for (size_t step = 0; step < n; ++step) {
      const size_t k = (c0 + step) % n;
      if (!flat[k]) {
        if (sid >= 0) mask[k] |= std::uint64_t{1} << sid;
        ++sid;
      }
      mask[k] |= std::uint64_t{1} << sid;
    }
    mask[c0] |= std::uint64_t{1} << sid;  // the first corner also ends the last side
    triangulate_cell(cyc, mask, V, out.triangles, scratch, cell_name);
    out.triangle_a.resize(out.triangles.size(), first.fa);
    out.triangle_b.resize(out.triangles.size(), first.fb);
    ++out.stats.cells;
    g0 = g1;
  }
  return out;
}

}  // namespace

}  // namespace polymorph
