// Alignment of the A and B maps of a patch: interior vertices moved onto common points, every
// move validated with the exact orientation predicate.
//
// Why the maps stay bijections: a map is a piecewise-linear map of a triangulated disk whose
// boundary goes, in order and injectively, onto the boundary of a convex polygon. If every
// triangle is strictly counter-clockwise, the map is a local homeomorphism in the interior
// that preserves orientation, and its degree over every point of the polygon equals the
// boundary's winding number, 1: so it is a bijection onto the polygon. Alignment never moves a
// boundary vertex and accepts a move only when every triangle around the moved vertex stays
// strictly counter-clockwise (exactly), so the invariant holds after every single move.

#include "polymorph/param/align.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <tuple>

#include "polymorph/core/error.h"
#include "polymorph/param/map_patches.h"
#include "polymorph/param/polygon_border.h"

namespace polymorph {

AlignMethod parse_align_method(std::string_view name) {
  if (name == "none") return AlignMethod::kNone;
  if (name == "vertices") return AlignMethod::kVertices;
  throw Error(ErrorCode::kInvalidArgument, "unknown alignment \"" + std::string(name) + "\" (expected none or vertices)");
}

std::string_view align_method_name(AlignMethod m) {
  switch (m) {
    case AlignMethod::kNone: return "none";
    case AlignMethod::kVertices: return "vertices";
  }
  return "none";
}

double AlignStats::matched_ratio() const {
  const int cap = std::min(interior_a, interior_b);
  return cap > 0 ? static_cast<double>(matched) / cap : 1.0;
}

namespace {

// Rounds to a multiple of 2^-bits, the overlay's input snapping (bits 0: unchanged).
// Multiples of 2^-bits stay fixed under every finer grid the overlay may fall back to.
using border::snap;

/// One map of the patch with its incidences.
class SideState {
 public:
  /// Interior points go on the 2^-grid_bits grid; the overlay rounds to 2^-snap_bits.
  /// `map` (may be null) gives the border points exactly as the overlay computes them.
  SideState(MappedPatchSide& s, const PatchMap* map, int grid_bits, int snap_bits) : s_(s), bits_(grid_bits) {
    const size_t n = s.uv.size();
    boundary_.assign(n, 0);
    for (int v : s.boundary) boundary_[static_cast<size_t>(v)] = 1;
    // Vertex -> incident triangles (CSR).
    tri_start_.assign(n + 1, 0);
    for (const auto& t : s.triangles)
      for (int c : t) ++tri_start_[static_cast<size_t>(c) + 1];
    for (size_t v = 0; v < n; ++v) tri_start_[v + 1] += tri_start_[v];
    tri_list_.resize(static_cast<size_t>(tri_start_[n]));
    std::vector<int> fill(tri_start_.begin(), tri_start_.end() - 1);
    for (size_t t = 0; t < s.triangles.size(); ++t)
      for (int c : s.triangles[t]) tri_list_[static_cast<size_t>(fill[static_cast<size_t>(c)]++)] = static_cast<int>(t);
    // Boundary positions as the overlay sees them on its grid (it recomputes them from the
    // chain parameter and rounds): a move is checked against both versions.
    boundary_snapped_ = s.uv;
    for (size_t v = 0; v < n; ++v)
      if (boundary_[v]) boundary_snapped_[v] = snap(s.uv[v], snap_bits);
    if (map && snap_bits > 0 && s.boundary_side.size() == s.boundary.size() && s.boundary_chain_t.size() == s.boundary.size()) {
      int prev = -1;
      for (size_t k = 0; k < s.boundary.size(); ++k) {
        const int sd = s.boundary_side[k];
        if (sd < 0 || sd >= static_cast<int>(map->sides.size())) break;
        boundary_snapped_[static_cast<size_t>(s.boundary[k])] = overlay_border_point(*map, sd, s.boundary_chain_t[k], sd != prev, snap_bits);
        prev = sd;
      }
      exact_border_ = true;
    }
    // Mean incident edge length in the plane (each edge seen from both of its triangles).
    scale_.assign(n, 0.0);
    std::vector<int> cnt(n, 0);
    for (const auto& t : s.triangles)
      for (int k = 0; k < 3; ++k) {
        const int a = t[static_cast<size_t>(k)], b = t[static_cast<size_t>((k + 1) % 3)];
        const double l = (s.uv[static_cast<size_t>(a)] - s.uv[static_cast<size_t>(b)]).norm();
        scale_[static_cast<size_t>(a)] += l;
        scale_[static_cast<size_t>(b)] += l;
        ++cnt[static_cast<size_t>(a)];
        ++cnt[static_cast<size_t>(b)];
      }
    for (size_t v = 0; v < n; ++v) scale_[v] = cnt[v] ? scale_[v] / cnt[v] : 0.0;
    matched_.assign(n, 0);
    pinned_.assign(n, 0);
  }

  size_t size() const { return s_.uv.size(); }
  bool boundary(int v) const { return boundary_[static_cast<size_t>(v)] != 0; }
  bool matched(int v) const { return matched_[static_cast<size_t>(v)] != 0; }
  void set_matched(int v) { matched_[static_cast<size_t>(v)] = pinned_[static_cast<size_t>(v)] = 1; }
  /// Matched, on an edge of the other map, or an end of an edge holding a vertex of the other
  /// map: it must not move any more.
  bool pinned(int v) const { return pinned_[static_cast<size_t>(v)] != 0; }
  void pin(int v) { pinned_[static_cast<size_t>(v)] = 1; }
  int grid_bits() const { return bits_; }
  bool on_grid(int v) const { return bits_ > 0 && snap(uv(v), bits_) == uv(v); }
  const std::vector<std::array<int, 3>>& triangles() const { return s_.triangles; }
  /// Border vertex v where the overlay puts it (when known exactly).
  bool exact_border() const { return exact_border_; }
  const Vec2& border_point(int v) const { return boundary_snapped_[static_cast<size_t>(v)]; }
  /// Neighbours of interior vertex v (after build_relaxation_weights).
  std::pair<const int*, const int*> neighbours(int v) const {
    return {nb_.data() + nb_start_[static_cast<size_t>(v)], nb_.data() + nb_start_[static_cast<size_t>(v) + 1]};
  }
  double scale(int v) const { return scale_[static_cast<size_t>(v)]; }
  const Vec2& uv(int v) const { return s_.uv[static_cast<size_t>(v)]; }
  int interior() const {
    int c = 0;
    for (char b : boundary_) c += b ? 0 : 1;
    return c;
  }

  /// Every triangle around v strictly counter-clockwise with v at p (exact), with the
  /// boundary as mapped and as snapped by the overlay.
  bool valid_at(int v, const Vec2& p) const {
    for (int k = tri_start_[static_cast<size_t>(v)]; k < tri_start_[static_cast<size_t>(v) + 1]; ++k) {
      const auto& t = s_.triangles[static_cast<size_t>(tri_list_[static_cast<size_t>(k)])];
      Vec2 q[3];
      bool on_boundary = false;
      for (int c = 0; c < 3; ++c) {
        const int w = t[static_cast<size_t>(c)];
        q[c] = w == v ? p : s_.uv[static_cast<size_t>(w)];
        on_boundary = on_boundary || boundary_[static_cast<size_t>(w)];
      }
      if (orientation_2d(q[0], q[1], q[2]) <= 0) return false;
      if (on_boundary) {
        for (int c = 0; c < 3; ++c) {
          const int w = t[static_cast<size_t>(c)];
          if (w != v && boundary_[static_cast<size_t>(w)]) q[c] = boundary_snapped_[static_cast<size_t>(w)];
        }
        if (orientation_2d(q[0], q[1], q[2]) <= 0) return false;
      }
    }
    return true;
  }

  void move(int v, const Vec2& p) { s_.uv[static_cast<size_t>(v)] = p; }

  /// 2D mean-value weights of every interior vertex w.r.t. its neighbours in the current
  /// (original) map: positive, and the current position is their weighted average.
  void build_relaxation_weights() {
    const size_t n = size();
    nb_start_.assign(n + 1, 0);
    nb_.clear();
    nbw_.clear();
    std::vector<std::pair<int, double>> ring;
    for (size_t v = 0; v < n; ++v) {
      nb_start_[v] = static_cast<int>(nb_.size());
      if (boundary_[v]) continue;
      ring.clear();
      const Vec2& pv = s_.uv[v];
      auto add = [&](int j, double w) {
        for (auto& e : ring)
          if (e.first == j) {
            e.second += w;
            return;
          }
        ring.emplace_back(j, w);
      };
      for (int k = tri_start_[v]; k < tri_start_[v + 1]; ++k) {
        const auto& t = s_.triangles[static_cast<size_t>(tri_list_[static_cast<size_t>(k)])];
        int c = 0;
        while (t[static_cast<size_t>(c)] != static_cast<int>(v)) ++c;
        const int j = t[static_cast<size_t>((c + 1) % 3)], l = t[static_cast<size_t>((c + 2) % 3)];
        const Vec2 dj = s_.uv[static_cast<size_t>(j)] - pv, dl = s_.uv[static_cast<size_t>(l)] - pv;
        const double nj = dj.norm(), nl = dl.norm();
        const double cr = dj.x() * dl.y() - dj.y() * dl.x(), dt = dj.dot(dl);
        // tan(alpha / 2) = sin / (1 + cos) for the angle alpha at v.
        const double ht = cr / std::max(nj * nl + dt, 1e-300);
        add(j, ht / std::max(nj, 1e-300));
        add(l, ht / std::max(nl, 1e-300));
      }
      double sum = 0;
      for (const auto& e : ring) sum += e.second;
      for (const auto& e : ring) {
        nb_.push_back(e.first);
        nbw_.push_back(sum > 0 ? e.second / sum : 1.0 / static_cast<double>(ring.size()));
      }
    }
    nb_start_[n] = static_cast<int>(nb_.size());
  }

  /// One Gauss-Seidel sweep over the unmatched interior vertices toward the weighted average
  /// of their neighbours; each move validated. \return moves applied.
  int relax() {
    int moved = 0;
    for (size_t v = 0; v < size(); ++v) {
      if (boundary_[v] || pinned_[v]) continue;
      Vec2 p = Vec2::Zero();
      for (int k = nb_start_[v]; k < nb_start_[v + 1]; ++k)
        p += nbw_[static_cast<size_t>(k)] * s_.uv[static_cast<size_t>(nb_[static_cast<size_t>(k)])];
      p = snap(p, bits_);
      if (p == s_.uv[v] || !std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
      if (valid_at(static_cast<int>(v), p)) {
        s_.uv[v] = p;
        ++moved;
      }
    }
    return moved;
  }

  /// Puts every interior vertex on the snapping grid where that keeps its triangles valid.
  void snap_interior() {
    for (size_t v = 0; v < size(); ++v) {
      if (boundary_[v]) continue;
      const Vec2 p = snap(s_.uv[v], bits_);
      if (p != s_.uv[v] && valid_at(static_cast<int>(v), p)) s_.uv[v] = p;
    }
  }

 private:
  MappedPatchSide& s_;
  int bits_;
  std::vector<char> boundary_, matched_, pinned_;
  std::vector<int> tri_start_, tri_list_;
  std::vector<Vec2> boundary_snapped_;
  bool exact_border_ = false;
  std::vector<double> scale_;
  std::vector<int> nb_start_, nb_;
  std::vector<double> nbw_;
};

/// Uniform grid over points of the polygon (inside [-1, 1]^2).
class PointGrid {
 public:
  PointGrid(const std::vector<int>& ids, const SideState& side, double cell) {
    cell_ = std::max(cell, 1e-9);
    dim_ = std::clamp(static_cast<int>(std::ceil(2.0 / cell_)), 1, 4096);
    cell_ = 2.0 / dim_;
    start_.assign(static_cast<size_t>(dim_) * dim_ + 1, 0);
    std::vector<int> key(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) {
      key[i] = cell_of(side.uv(ids[i]));
      ++start_[static_cast<size_t>(key[i]) + 1];
    }
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(ids.size());
    std::vector<int> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < ids.size(); ++i) items_[static_cast<size_t>(fill[static_cast<size_t>(key[i])]++)] = ids[i];
  }

  /// Calls f(id) for every point in the cells meeting the disk (p, r).
  template <class F>
  void near(const Vec2& p, double r, F f) const {
    const int x0 = coord(p.x() - r), x1 = coord(p.x() + r), y0 = coord(p.y() - r), y1 = coord(p.y() + r);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const size_t c = static_cast<size_t>(y) * static_cast<size_t>(dim_) + static_cast<size_t>(x);
        for (int k = start_[c]; k < start_[c + 1]; ++k) f(items_[static_cast<size_t>(k)]);
      }
  }

 private:
  int coord(double x) const { return std::clamp(static_cast<int>(std::floor((x + 1.0) / cell_)), 0, dim_ - 1); }
  int cell_of(const Vec2& p) const { return coord(p.y()) * dim_ + coord(p.x()); }
  double cell_ = 1;
  int dim_ = 1;
  std::vector<int> start_, items_;
};

struct Candidate {
  double d;
  int a, b;
};

/// One matching pass over the unmatched interior vertices. \return pairs matched.
int match_pass(SideState& A, SideState& B, const AlignOptions& opt, AlignStats& st) {
  std::vector<int> ib;
  double scale_sum = 0;
  for (int v = 0; v < static_cast<int>(B.size()); ++v)
    if (!B.boundary(v) && !B.pinned(v)) {
      ib.push_back(v);
      scale_sum += B.scale(v);
    }
  if (ib.empty()) return 0;
  const double mean_scale = scale_sum / static_cast<double>(ib.size());
  const PointGrid grid(ib, B, std::max(opt.rho * mean_scale, 2.0 / std::sqrt(4.0 * static_cast<double>(ib.size()))));
  std::vector<Candidate> cand;
  for (int a = 0; a < static_cast<int>(A.size()); ++a) {
    if (A.boundary(a) || A.pinned(a)) continue;
    const Vec2& pa = A.uv(a);
    const double r = opt.rho * A.scale(a);
    grid.near(pa, r, [&](int b) {
      const double d = (B.uv(b) - pa).norm();
      if (d < opt.rho * std::min(A.scale(a), B.scale(b))) cand.push_back({d, a, b});
    });
  }
  std::sort(cand.begin(), cand.end(), [](const Candidate& x, const Candidate& y) { return std::tie(x.d, x.a, x.b) < std::tie(y.d, y.a, y.b); });
  st.candidates += static_cast<int>(cand.size());
  int matched = 0;
  for (const Candidate& c : cand) {
    if (A.pinned(c.a) || B.pinned(c.b)) continue;
    const Vec2 pa = A.uv(c.a), pb = B.uv(c.b);
    if (pa == pb) {
      A.set_matched(c.a);
      B.set_matched(c.b);
      ++st.already_equal;
      ++matched;
      continue;
    }
    // Targets: the midpoint (both move half-way), B's point (only A moves), A's point.
    const int g = A.grid_bits();
    const Vec2 targets[3] = {snap(Vec2(0.5 * (pa + pb)), g), snap(pb, g), snap(pa, g)};
    bool done = false;
    for (const Vec2& t : targets) {
      if ((t == pa || A.valid_at(c.a, t)) && (t == pb || B.valid_at(c.b, t))) {
        if (t != pa) {
          A.move(c.a, t);
          ++st.moved_a;
        }
        if (t != pb) {
          B.move(c.b, t);
          ++st.moved_b;
        }
        A.set_matched(c.a);
        B.set_matched(c.b);
        ++matched;
        done = true;
        break;
      }
    }
    if (!done) ++st.rejected;
  }
  return matched;
}

/// Points placed on an edge of the other map are at multiples of 1/2^kEdgeStepBits of it: with
/// both ends on the 2^-grid grid they are exact doubles on the overlay's 2^-snap_bits grid,
/// exactly on the segment (the overlay sees a vertex on an edge, not a near miss).
constexpr int kEdgeStepBits = 4;

struct EdgeCandidate {
  double d;
  int x, u, w;
};

/// A point of the 2^-grid grid nearest to p among those congruent to the border point b
/// (their difference a multiple of 2^-grid): then b + k/16 (p' - b) is exact on the overlay's
/// grid for every k. Exact arithmetic: p and b are on the overlay's grid.
Vec2 congruent_point(const Vec2& p, const Vec2& b, int grid) {
  const Vec2 d = p - b;
  return b + Vec2(std::ldexp(std::nearbyint(std::ldexp(d.x(), grid)), -grid), std::ldexp(std::nearbyint(std::ldexp(d.y(), grid)), -grid));
}

/// An edge from a border vertex to an interior vertex that a vertex of the other map can be
/// put on exactly: the border point is known as the overlay computes it, and the interior end
/// is free to move onto a congruent grid point (or already is one).
bool fan_edge_usable(const SideState& T, int u, int w) {
  if (!T.exact_border() || T.boundary(u) == T.boundary(w)) return false;
  const int b = T.boundary(u) ? u : w, in = T.boundary(u) ? w : u;
  if (!T.pinned(in)) return true;
  return congruent_point(T.uv(in), T.border_point(b), T.grid_bits()) == T.uv(in);
}

/// Candidates (x, edge u-w) for vertices x of S onto edges of T whose ends are grid points
/// (interior edges) or that are usable fan edges (fan_edge_usable).
std::vector<EdgeCandidate> edge_candidates(const SideState& S, const SideState& T, double rho) {
  std::vector<std::array<int, 2>> edges;
  double len_sum = 0;
  for (const auto& t : T.triangles())
    for (int k = 0; k < 3; ++k) {
      const int u = t[static_cast<size_t>(k)], w = t[static_cast<size_t>((k + 1) % 3)];
      if (u > w || (T.boundary(u) && T.boundary(w))) continue;  // each edge once; no polygon sides
      if (!fan_edge_usable(T, u, w) && (T.boundary(u) || T.boundary(w) || !T.on_grid(u) || !T.on_grid(w))) continue;
      edges.push_back({u, w});
      len_sum += (T.uv(u) - T.uv(w)).norm();
    }
  std::vector<EdgeCandidate> out;
  if (edges.empty()) return out;
  // Edges binned by bounding box.
  const double cell = std::max(len_sum / static_cast<double>(edges.size()), 2.0 / 1024);
  const int dim = std::clamp(static_cast<int>(std::ceil(2.0 / cell)), 1, 1024);
  const double h = 2.0 / dim;
  auto coord = [&](double x) { return std::clamp(static_cast<int>(std::floor((x + 1.0) / h)), 0, dim - 1); };
  std::vector<int> start(static_cast<size_t>(dim) * dim + 1, 0), items;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> fill;
    if (pass == 1) {
      for (size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
      items.resize(static_cast<size_t>(start.back()));
      fill.assign(start.begin(), start.end() - 1);
    }
    for (size_t e = 0; e < edges.size(); ++e) {
      const Vec2 &p = T.uv(edges[e][0]), &q = T.uv(edges[e][1]);
      for (int y = coord(std::min(p.y(), q.y())); y <= coord(std::max(p.y(), q.y())); ++y)
        for (int x = coord(std::min(p.x(), q.x())); x <= coord(std::max(p.x(), q.x())); ++x) {
          const size_t c = static_cast<size_t>(y) * static_cast<size_t>(dim) + static_cast<size_t>(x);
          if (pass == 0) ++start[c + 1];
          else items[static_cast<size_t>(fill[c]++)] = static_cast<int>(e);
        }
    }
  }
  std::vector<int> seen(edges.size(), -1);
  for (int x = 0; x < static_cast<int>(S.size()); ++x) {
    if (S.boundary(x) || S.pinned(x)) continue;
    const Vec2& px = S.uv(x);
    const double r = rho * S.scale(x);
    for (int cy = coord(px.y() - r); cy <= coord(px.y() + r); ++cy)
      for (int cx = coord(px.x() - r); cx <= coord(px.x() + r); ++cx) {
        const size_t c = static_cast<size_t>(cy) * static_cast<size_t>(dim) + static_cast<size_t>(cx);
        for (int k = start[c]; k < start[c + 1]; ++k) {
          const int e = items[static_cast<size_t>(k)];
          if (seen[static_cast<size_t>(e)] == x) continue;
          seen[static_cast<size_t>(e)] = x;
          const Vec2 &pu = T.uv(edges[static_cast<size_t>(e)][0]), &pw = T.uv(edges[static_cast<size_t>(e)][1]);
          const Vec2 dw = pw - pu;
          const double l2 = dw.squaredNorm();
          if (!(l2 > 0)) continue;
          const double t = std::clamp((px - pu).dot(dw) / l2, 0.0, 1.0);
          const double d = (pu + t * dw - px).norm();
          if (d < r) out.push_back({d, x, edges[static_cast<size_t>(e)][0], edges[static_cast<size_t>(e)][1]});
        }
      }
  }
  return out;
}

/// Point of T's edge u-w nearest to x among the multiples of 1/2^kEdgeStepBits strictly inside.
Vec2 edge_point(const Vec2& px, const Vec2& pu, const Vec2& pw) {
  const Vec2 dw = pw - pu;  // exact: both ends on the grid
  const double steps = std::ldexp(1.0, kEdgeStepBits);
  const double t = (px - pu).dot(dw) / dw.squaredNorm();
  const double k = std::clamp(std::nearbyint(t * steps), 1.0, steps - 1.0);
  return pu + dw * (k / steps);  // exact: products and sum stay within 53 bits on the grid
}

/// Vertex-on-edge pass: unpinned interior vertices of either map are moved onto nearby edges
/// of the other map (the overlay then splits the edge there instead of crossing it near the
/// vertex). \return vertices placed.
int edge_pass(SideState& A, SideState& B, const AlignOptions& opt, AlignStats& st) {
  struct Item {
    EdgeCandidate c;
    int side;  // 0: A vertex onto a B edge
  };
  std::vector<Item> items;
  for (const auto& c : edge_candidates(A, B, opt.rho_edge)) items.push_back({c, 0});
  for (const auto& c : edge_candidates(B, A, opt.rho_edge)) items.push_back({c, 1});
  std::sort(items.begin(), items.end(), [](const Item& x, const Item& y) {
    return std::tie(x.c.d, x.side, x.c.x, x.c.u, x.c.w) < std::tie(y.c.d, y.side, y.c.x, y.c.u, y.c.w);
  });
  st.edge_candidates += static_cast<int>(items.size());
  int placed = 0;
  for (const Item& it : items) {
    SideState& S = it.side == 0 ? A : B;
    SideState& T = it.side == 0 ? B : A;
    const EdgeCandidate& c = it.c;
    if (S.pinned(c.x)) continue;
    Vec2 pu, pw;
    int adjust = -1;  // interior end of a fan edge to move onto a congruent grid point
    Vec2 adjusted = Vec2::Zero();
    if (!T.boundary(c.u) && !T.boundary(c.w)) {
      if (!T.on_grid(c.u) || !T.on_grid(c.w)) continue;
      pu = T.uv(c.u);
      pw = T.uv(c.w);
    } else {
      if (!fan_edge_usable(T, c.u, c.w)) continue;
      const int b = T.boundary(c.u) ? c.u : c.w, in = T.boundary(c.u) ? c.w : c.u;
      pu = T.border_point(b);
      pw = congruent_point(T.uv(in), pu, T.grid_bits());
      if (pw != T.uv(in)) {
        if (!T.valid_at(in, pw)) {
          ++st.rejected;
          continue;
        }
        adjust = in;
        adjusted = pw;
      }
    }
    const Vec2 p = edge_point(S.uv(c.x), pu, pw);
    if ((p - S.uv(c.x)).norm() >= opt.rho_edge * S.scale(c.x) || !S.valid_at(c.x, p)) {
      ++st.rejected;
      continue;
    }
    if (adjust >= 0) {
      T.move(adjust, adjusted);
      ++(it.side == 0 ? st.moved_b : st.moved_a);
    }
    S.move(c.x, p);
    S.pin(c.x);
    T.pin(c.u);
    T.pin(c.w);
    ++(it.side == 0 ? st.on_edge_a : st.on_edge_b);
    ++(it.side == 0 ? st.moved_a : st.moved_b);
    ++placed;
  }
  return placed;
}

/// The edges of one map binned by bounding box, for crossing counts against segments of the
/// other map (the map must not move while it is in use).
class EdgeGrid {
 public:
  explicit EdgeGrid(const SideState& T) : T_(T) {
    double len = 0;
    for (const auto& t : T.triangles())
      for (int k = 0; k < 3; ++k) {
        const int u = t[static_cast<size_t>(k)], w = t[static_cast<size_t>((k + 1) % 3)];
        if (u > w || (T.boundary(u) && T.boundary(w))) continue;
        edges_.push_back({u, w});
        len += (T.uv(u) - T.uv(w)).norm();
      }
    if (edges_.empty()) return;
    const double cell = std::max(len / static_cast<double>(edges_.size()), 2.0 / 1024);
    dim_ = std::clamp(static_cast<int>(std::ceil(2.0 / cell)), 1, 1024);
    h_ = 2.0 / dim_;
    start_.assign(static_cast<size_t>(dim_) * dim_ + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<int> fill;
      if (pass == 1) {
        for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
        items_.resize(static_cast<size_t>(start_.back()));
        fill.assign(start_.begin(), start_.end() - 1);
      }
      for (size_t e = 0; e < edges_.size(); ++e) {
        const Vec2 &p = T.uv(edges_[e][0]), &q = T.uv(edges_[e][1]);
        for (int y = coord(std::min(p.y(), q.y())); y <= coord(std::max(p.y(), q.y())); ++y)
          for (int x = coord(std::min(p.x(), q.x())); x <= coord(std::max(p.x(), q.x())); ++x) {
            const size_t c = static_cast<size_t>(y) * static_cast<size_t>(dim_) + static_cast<size_t>(x);
            if (pass == 0) ++start_[c + 1];
            else items_[static_cast<size_t>(fill[c]++)] = static_cast<int>(e);
          }
      }
    }
    stamp_.assign(edges_.size(), 0);
  }

  /// Edges meeting the box of the disk (p, r) or of the segment p-q: f(u, w).
  template <class F>
  void in_box(const Vec2& lo, const Vec2& hi, F f) {
    if (edges_.empty()) return;
    ++tick_;
    for (int y = coord(lo.y()); y <= coord(hi.y()); ++y)
      for (int x = coord(lo.x()); x <= coord(hi.x()); ++x) {
        const size_t c = static_cast<size_t>(y) * static_cast<size_t>(dim_) + static_cast<size_t>(x);
        for (int k = start_[c]; k < start_[c + 1]; ++k) {
          const int e = items_[static_cast<size_t>(k)];
          if (stamp_[static_cast<size_t>(e)] == tick_) continue;
          stamp_[static_cast<size_t>(e)] = tick_;
          f(edges_[static_cast<size_t>(e)][0], edges_[static_cast<size_t>(e)][1]);
        }
      }
  }

  /// Proper crossings (exact) of the segment p-q with the edges of T.
  int crossings(const Vec2& p, const Vec2& q) {
    int n = 0;
    in_box(p.cwiseMin(q), p.cwiseMax(q), [&](int u, int w) {
      const Vec2 &pu = T_.uv(u), &pw = T_.uv(w);
      if (std::max(pu.x(), pw.x()) < std::min(p.x(), q.x()) || std::min(pu.x(), pw.x()) > std::max(p.x(), q.x()) ||
          std::max(pu.y(), pw.y()) < std::min(p.y(), q.y()) || std::min(pu.y(), pw.y()) > std::max(p.y(), q.y()))
        return;
      const int o1 = orientation_2d(p, q, pu), o2 = orientation_2d(p, q, pw);
      if (o1 * o2 >= 0) return;
      const int o3 = orientation_2d(pu, pw, p), o4 = orientation_2d(pu, pw, q);
      if (o3 * o4 < 0) ++n;
    });
    return n;
  }

 private:
  int coord(double x) const { return std::clamp(static_cast<int>(std::floor((x + 1.0) / h_)), 0, dim_ - 1); }
  const SideState& T_;
  std::vector<std::array<int, 2>> edges_;
  int dim_ = 1;
  double h_ = 2.0;
  std::vector<int> start_, items_;
  std::vector<unsigned> stamp_;
  unsigned tick_ = 0;
};

/// Crossing-count refinement: every unpinned interior vertex x of S tries the nearby free
/// interior vertices of T and points on nearby edges of T (grid-point ends) as new positions,
/// and takes the valid one that most lowers (crossings of x's edges with T's edges) minus
/// (1 when x lands on a T vertex: one merged vertex fewer). \return moves applied.
int refine_pass(SideState& S, SideState& T, const AlignOptions& opt, AlignStats& st, int side) {
  EdgeGrid grid(T);
  std::vector<int> ti;
  for (int v = 0; v < static_cast<int>(T.size()); ++v)
    if (!T.boundary(v)) ti.push_back(v);
  if (ti.empty()) return 0;
  double scale_sum = 0;
  for (int v : ti) scale_sum += T.scale(v);
  const PointGrid points(ti, T, scale_sum / static_cast<double>(ti.size()));
  const double radius = std::max(opt.rho, opt.rho_edge);
  int moves = 0;
  struct Option {
    double d;
    Vec2 p;
    int t;  // T vertex landed on, or -1; edge ends in u, w
    int u, w;
  };
  std::vector<Option> options;
  for (int x = 0; x < static_cast<int>(S.size()); ++x) {
    if (S.boundary(x) || S.pinned(x)) continue;
    const Vec2 px = S.uv(x);
    const double r = radius * S.scale(x);
    options.clear();
    points.near(px, r, [&](int t) {
      if (T.matched(t)) return;
      const double d = (T.uv(t) - px).norm();
      if (d < r) options.push_back({d, T.uv(t), t, -1, -1});
    });
    if (opt.snap_bits > kEdgeStepBits)
      grid.in_box(Vec2(px.x() - r, px.y() - r), Vec2(px.x() + r, px.y() + r), [&](int u, int w) {
        if (T.boundary(u) || T.boundary(w) || !T.on_grid(u) || !T.on_grid(w)) return;
        const Vec2 p = edge_point(px, T.uv(u), T.uv(w));
        const double d = (p - px).norm();
        if (d < r) options.push_back({d, p, -1, u, w});
      });
    if (options.empty()) continue;
    std::sort(options.begin(), options.end(), [](const Option& a, const Option& b) { return a.d < b.d; });
    if (options.size() > 8) options.resize(8);
    // Plain variables, not a structured binding: clang 14 (the fuzz preset) cannot capture those.
    const std::pair<const int*, const int*> nb = S.neighbours(x);
    const int* const nb0 = nb.first;
    const int* const nb1 = nb.second;
    auto cost = [&](const Vec2& p) {
      int c = 0;
      for (const int* y = nb0; y != nb1; ++y) c += grid.crossings(p, S.uv(*y));
      return c;
    };
    const int current = cost(px);
    int best = current;
    const Option* chosen = nullptr;
    for (const Option& o : options) {
      const int c = cost(o.p) - (o.t >= 0 ? 1 : 0);
      if (c < best && S.valid_at(x, o.p)) {
        best = c;
        chosen = &o;
      }
    }
    if (!chosen) continue;
    S.move(x, chosen->p);
    ++(side == 0 ? st.moved_a : st.moved_b);
    ++st.refined;
    ++moves;
    if (chosen->t >= 0) {
      S.set_matched(x);
      T.set_matched(chosen->t);
      ++st.matched;
    } else {
      S.pin(x);
      T.pin(chosen->u);
      T.pin(chosen->w);
      ++(side == 0 ? st.on_edge_a : st.on_edge_b);
    }
  }
  return moves;
}

}  // namespace

bool align_move_is_valid(const MappedPatchSide& side, int v, const Vec2& p, int snap_bits) {
  if (v < 0 || v >= static_cast<int>(side.uv.size())) return false;
  MappedPatchSide copy = side;
  const SideState s(copy, nullptr, snap_bits, snap_bits);
  return !s.boundary(v) && s.valid_at(v, p);
}

AlignStats align_maps(PatchMap& map, const AlignOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  AlignStats st;
  // Interior points on a grid 2^kEdgeStepBits times coarser than the overlay's, so that
  // points at 1/2^kEdgeStepBits steps of an edge are on the overlay's grid.
  const int grid = opt.snap_bits > kEdgeStepBits ? opt.snap_bits - kEdgeStepBits : opt.snap_bits;
  SideState A(map.a, &map, grid, opt.snap_bits), B(map.b, &map, grid, opt.snap_bits);
  st.interior_a = A.interior();
  st.interior_b = B.interior();
  if (opt.method == AlignMethod::kNone || st.interior_a == 0 || st.interior_b == 0) {
    st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    return st;
  }
  A.build_relaxation_weights();
  B.build_relaxation_weights();
  // Interior points on the overlay's grid first, so that what is validated here is what the
  // overlay sees.
  A.snap_interior();
  B.snap_interior();
  st.matched += match_pass(A, B, opt, st);
  for (int s = 0; s < opt.sweeps; ++s) {
    const int ra = A.relax(), rb = B.relax();
    st.relaxed += ra + rb;
    st.moved_a += ra;
    st.moved_b += rb;
    st.matched += match_pass(A, B, opt, st);
  }
  if (opt.rho_edge > 0 && opt.snap_bits > kEdgeStepBits) edge_pass(A, B, opt, st);
  for (int r = 0; r < opt.refine; ++r) {
    const int ma = refine_pass(A, B, opt, st, 0), mb = refine_pass(B, A, opt, st, 1);
    if (ma + mb == 0) break;
  }
  st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

AlignStats align_patch(const Decomposition& d, PatchMap& map, const AlignOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  AlignStats st = align_maps(map, opt);
  if (opt.method == AlignMethod::kNone) return st;
  auto refresh = [&](const SurfaceMesh& mesh, const MappedPatchSide& side, PatchMapStats& ps, char name) {
    refresh_mapping_stats(mesh, side, ps);
    if (ps.flips > 0)
      throw Error(ErrorCode::kMappingFailed,
                  "patch " + std::to_string(map.patch) + " (mesh " + std::string(1, name) + "): alignment left " +
                      std::to_string(ps.flips) + " inverted triangles",
                  {{"patch", map.patch}, {"flips", ps.flips}});
  };
  refresh(d.mesh_a, map.a, map.stats_a, 'a');
  refresh(d.mesh_b, map.b, map.stats_b, 'b');
  st.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

nlohmann::json align_stats_json(const std::vector<AlignStats>& per_patch, const AlignOptions& opt,
                                const ChainAlignStats& chains) {
  AlignStats tot;
  long cap = 0;
  nlohmann::json patches = nlohmann::json::array();
  auto fields = [](const AlignStats& s) {
    return nlohmann::json{{"matched", s.matched},         {"matched_ratio", s.matched_ratio()}, {"interior_a", s.interior_a},
                          {"interior_b", s.interior_b},   {"candidates", s.candidates},         {"moved_a", s.moved_a},
                          {"moved_b", s.moved_b},         {"rejected", s.rejected},             {"relaxed", s.relaxed},
                          {"already_equal", s.already_equal}, {"on_edge_a", s.on_edge_a},
                          {"on_edge_b", s.on_edge_b},     {"refined", s.refined},     {"edge_candidates", s.edge_candidates}, {"ms", s.ms}};
  };
  for (size_t p = 0; p < per_patch.size(); ++p) {
    const AlignStats& s = per_patch[p];
    tot.interior_a += s.interior_a;
    tot.interior_b += s.interior_b;
    tot.candidates += s.candidates;
    tot.matched += s.matched;
    tot.already_equal += s.already_equal;
    tot.moved_a += s.moved_a;
    tot.moved_b += s.moved_b;
    tot.rejected += s.rejected;
    tot.relaxed += s.relaxed;
    tot.refined += s.refined;
    tot.on_edge_a += s.on_edge_a;
    tot.on_edge_b += s.on_edge_b;
    tot.edge_candidates += s.edge_candidates;
    tot.ms += s.ms;
    cap += std::min(s.interior_a, s.interior_b);
    nlohmann::json j = fields(s);
    j["patch"] = p;
    patches.push_back(std::move(j));
  }
  nlohmann::json out = fields(tot);
  out["matched_ratio"] = cap > 0 ? static_cast<double>(tot.matched) / static_cast<double>(cap) : 1.0;
  out["method"] = std::string(align_method_name(opt.method));
  out["rho"] = opt.rho;
  out["sweeps"] = opt.sweeps;
  out["rho_edge"] = opt.rho_edge;
  out["rho_chain"] = opt.rho_chain;
  out["refine"] = opt.refine;
  out["chains"] = {{"vertices_a", chains.vertices_a}, {"vertices_b", chains.vertices_b}, {"matched", chains.matched}};
  out["patches"] = std::move(patches);
  return out;
}

}  // namespace polymorph
