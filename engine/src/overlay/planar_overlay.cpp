// Overlay of the A and B triangulations of one polygon (see overlay.h for the method). The
// stages run over one OverlayState: boundary, edge traces (edge_tracing.cpp), overlay vertices,
// directed edge pieces, vertex records, cells (planar_overlay_triangulation.cpp). Where A and B
// are handled alike, side index s is 0 for A and 1 for B, and 1 - s is the other mesh.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "planar_overlay_internal.h"
#include "polymorph/overlay/overlay.h"
#include "polymorph/overlay/predicates.h"

namespace polymorph {
namespace {

using namespace overlay::detail;
using overlay::orient2d_value;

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

// Chain parameters of an A and a B border vertex closer than this are one point.
constexpr double kBorderParamTolerance = 1e-9;

// A merged boundary point: an A vertex, a B vertex, or both, on polygon side `side`.
struct BoundaryPoint {
  std::array<int, 2> v{-1, -1};  // the A vertex, the B vertex (-1: none)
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
      bp = {{va, -1}, sa, A.s[static_cast<size_t>(va)], A.t[static_cast<size_t>(va)], false};
      ++i;
    } else if (va < 0 || sb < sa) {
      if (cb) fail("patch " + std::to_string(map.patch) + ": polygon corner " + std::to_string(sb) + " is not a vertex of mesh A");
      bp = {{-1, vb}, sb, B.s[static_cast<size_t>(vb)], B.t[static_cast<size_t>(vb)], false};
      ++j;
    } else if (ca || cb) {
      if (!(ca && cb)) fail("patch " + std::to_string(map.patch) + ": polygon corner " + std::to_string(sa) + " is not a vertex of both meshes");
      bp = {{va, vb}, sa, 0.0, A.t[static_cast<size_t>(va)], true};
      ++i;
      ++j;
    } else {
      const double ta = A.t[static_cast<size_t>(va)], tb = B.t[static_cast<size_t>(vb)];
      const double pa = A.s[static_cast<size_t>(va)], pb = B.s[static_cast<size_t>(vb)];
      if (std::abs(ta - tb) <= tol) {
        bp = {{va, vb}, sa, pa, ta, false};
        ++i;
        ++j;
      } else if (pa < pb) {
        bp = {{va, -1}, sa, pa, ta, false};
        ++i;
      } else {
        bp = {{-1, vb}, sb, pb, tb, false};
        ++j;
      }
    }
    out.push_back(bp);
  }
  return out;
}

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

// The fields of an overlay vertex that refer to side s's input (0: A, 1: B).
struct SideRef {
  int& v;
  int& edge;
  int& tri;
  Vec3& bary;
};
SideRef side_ref(PlanarVertex& pv, int s) {
  return s == 0 ? SideRef{pv.a, pv.a_edge, pv.a_tri, pv.a_bary} : SideRef{pv.b, pv.b_edge, pv.b_tri, pv.b_bary};
}

// Everything the stages of one overlay share.
struct OverlayState {
  OverlayState(const PatchMap& m, int bits)
      : map(m), tri{build_tri(m, m.a, "A", bits), build_tri(m, m.b, "B", bits)}, where("patch " + std::to_string(m.patch)) {}

  const PatchMap& map;
  std::array<Tri2, 2> tri;  // A, B
  const std::string where;
  PlanarOverlay out;
  std::vector<BoundaryPoint> bpts;
  // Per side s and vertex v of tri[s]: its location in tri[1 - s]; for a border vertex inside
  // a border edge of tri[1 - s], its parameter lam from that edge's vertex from[s][v] (from -1:
  // projected instead).
  std::array<std::vector<Loc>, 2> loc;
  std::array<std::vector<double>, 2> lam;
  std::array<std::vector<int>, 2> from;
  std::array<std::vector<int>, 2> piece_edge;  // border edge of tri[s] holding [bpts[k], bpts[k + 1]]
  std::array<Traces, 2> traces;
  std::array<std::vector<int>, 2> id;  // overlay vertex of each input vertex
  int first_crossing = 0;
  std::vector<std::array<int, 2>> crossing_edges;  // (A edge, B edge) per crossing, in creation order
  std::vector<int> crossing_refs;
  std::vector<HalfPiece> pieces;
};

// 1a. Boundary: merge by chain parameter. Identified border vertices take A's parameter and
// position on B too, so that the predicates see one point. The unsnapped last resort
// identifies equal parameters only.
void merge_border(OverlayState& st, int bits) {
  const Tri2& A = st.tri[0];
  Tri2& B = st.tri[1];
  st.bpts = merge_boundaries(st.map, A, B, bits > 0 ? kBorderParamTolerance : 0.0);
  for (const BoundaryPoint& bp : st.bpts)
    if (bp.v[0] >= 0 && bp.v[1] >= 0) {
      B.uv[static_cast<size_t>(bp.v[1])] = A.uv[static_cast<size_t>(bp.v[0])];
      B.s[static_cast<size_t>(bp.v[1])] = A.s[static_cast<size_t>(bp.v[0])];
      B.t[static_cast<size_t>(bp.v[1])] = A.t[static_cast<size_t>(bp.v[0])];
    }
  double prev = -1.0;
  int prev_side = -1;
  for (int v : st.map.b.boundary) {
    const int sd = B.side[static_cast<size_t>(v)];
    if (sd == prev_side && !(B.s[static_cast<size_t>(v)] > prev)) fail(B.name + ": border vertices collapse on side " + std::to_string(sd));
    prev = B.s[static_cast<size_t>(v)];
    prev_side = sd;
  }
}

// 1b. Symbolic locations of the border vertices of each mesh in the other (a vertex, or a
// border edge with the parameter along it), and the border edges holding each border piece.
void locate_border(OverlayState& st) {
  const std::vector<BoundaryPoint>& bpts = st.bpts;
  const size_t m = bpts.size();
  // Per side: last vertex at or before each point, first vertex strictly after it
  // (cyclically; point 0 is corner 0 on both).
  std::array<std::vector<int>, 2> prev, next;
  for (int s = 0; s < 2; ++s) {
    st.loc[s].assign(static_cast<size_t>(st.tri[s].n_vertices), Loc{});
    st.lam[s].assign(static_cast<size_t>(st.tri[s].n_vertices), 0.0);
    st.from[s].assign(static_cast<size_t>(st.tri[s].n_vertices), -1);
    st.piece_edge[s].resize(m);
    prev[s].resize(m);
    next[s].resize(m);
    int last = bpts[0].v[s];
    for (size_t k = 0; k < m; ++k) {
      if (bpts[k].v[s] >= 0) last = bpts[k].v[s];
      prev[s][k] = last;
    }
    int nxt = bpts[0].v[s];
    for (size_t k = m; k-- > 0;) {
      next[s][k] = nxt;
      if (bpts[k].v[s] >= 0) nxt = bpts[k].v[s];
    }
  }
  auto end_s = [&](const Tri2& T, int v, int side) {  // position of v on `side` (1 for the next corner)
    return T.side[static_cast<size_t>(v)] == side ? T.s[static_cast<size_t>(v)] : 1.0;
  };
  for (size_t k = 0; k < m; ++k) {
    const BoundaryPoint& bp = bpts[k];
    const std::array<int, 2> e = {st.tri[0].edge(prev[0][k], next[0][k]), st.tri[1].edge(prev[1][k], next[1][k])};
    if (e[0] < 0 || e[1] < 0) fail(st.where + ": boundary merge found no border edge at side " + std::to_string(bp.side));
    for (int s = 0; s < 2; ++s) st.piece_edge[s][k] = bp.v[s] >= 0 ? st.tri[s].edge(bp.v[s], next[s][k]) : e[s];
    if (bp.v[0] >= 0 && bp.v[1] >= 0) {
      st.loc[0][static_cast<size_t>(bp.v[0])] = {Loc::kVertex, bp.v[1]};
      st.loc[1][static_cast<size_t>(bp.v[1])] = {Loc::kVertex, bp.v[0]};
      continue;
    }
    const int s = bp.v[0] >= 0 ? 0 : 1, o = 1 - s;  // the mesh with the vertex, the other one
    const size_t v = static_cast<size_t>(bp.v[s]);
    const Tri2& T = st.tri[o];
    const int u = prev[o][k], w = next[o][k];
    const double su = T.s[static_cast<size_t>(u)], sw = end_s(T, w, bp.side);
    st.loc[s][v] = {Loc::kEdge, e[o]};
    st.lam[s][v] = (bp.s - su) / (sw - su);
    st.from[s][v] = u;
  }
}

// 3. Overlay vertices: A vertices, B vertices not on an A vertex, then the crossings (counted
// here, numbered when the pieces find them).
void number_vertices(OverlayState& st) {
  std::vector<PlanarVertex>& V = st.out.vertices;
  const int na = st.tri[0].n_vertices, nb = st.tri[1].n_vertices;
  V.reserve(static_cast<size_t>(na + nb));
  st.id[0].resize(static_cast<size_t>(na));
  st.id[1].resize(static_cast<size_t>(nb));
  for (int i = 0; i < na; ++i) {
    st.id[0][static_cast<size_t>(i)] = static_cast<int>(V.size());
    V.emplace_back();
  }
  for (int j = 0; j < nb; ++j) {
    const Loc& l = st.loc[1][static_cast<size_t>(j)];
    if (l.kind == Loc::kVertex) {
      st.id[1][static_cast<size_t>(j)] = st.id[0][static_cast<size_t>(l.id)];
    } else {
      st.id[1][static_cast<size_t>(j)] = static_cast<int>(V.size());
      V.emplace_back();
    }
  }
  st.first_crossing = static_cast<int>(V.size());
}

// The overlay vertex of the crossing of A edge ea and B edge eb, created at its first sight.
class Crossings {
 public:
  Crossings(OverlayState& st, size_t expected) : st_(st), crossing_of_(expected) {}
  int operator()(int ea, int eb) {
    const std::uint64_t key = (static_cast<std::uint64_t>(static_cast<std::uint32_t>(ea)) << 32) | static_cast<std::uint32_t>(eb);
    const auto [id, inserted] = crossing_of_.try_emplace(key, st_.first_crossing + static_cast<int>(st_.crossing_edges.size()));
    if (inserted) {
      st_.crossing_edges.push_back({ea, eb});
      st_.crossing_refs.push_back(0);
    }
    ++st_.crossing_refs[static_cast<size_t>(id - st_.first_crossing)];
    return id;
  }

 private:
  OverlayState& st_;
  FlatMap crossing_of_;
};

// 4a. The overlay vertices along trace ti of side s into ids: its ends, T's vertices inside
// the edge, the crossings.
void trace_vertices(OverlayState& st, int s, size_t ti, Crossings& crossing, std::vector<int>& ids) {
  const Tri2& S = st.tri[s];
  const Traces& traces = st.traces[s];
  const auto& id_s = st.id[s];
  const auto& id_t = st.id[1 - s];
  const auto& loc_t_of_s = st.loc[1 - s];  // locations of T's vertices in S
  const int e = traces.edge[ti];
  const int u = traces.from[ti], w = S.other(e, u);
  const Loc* pts = traces.pts.data() + traces.pts_off[ti];
  const size_t n_pts = traces.pts_off[ti + 1] - traces.pts_off[ti];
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
      ids[j] = s == 0 ? crossing(e, l.id) : crossing(l.id, e);
    } else {
      fail(S.name + ": edge " + std::to_string(e) + " trace has an unexpected inner point");
    }
  }
}

// 4b. The directed pieces of the traces of side s, each with the cell on its left.
void emit_trace_pieces(OverlayState& st, int s, Crossings& crossing) {
  const Tri2& S = st.tri[s];
  const Tri2& T = st.tri[1 - s];
  const Traces& traces = st.traces[s];
  std::vector<int> ids;
  for (size_t ti = 0; ti < traces.size(); ++ti) {
    const int e = traces.edge[ti];
    const int u = traces.from[ti];
    const int ls = S.left(e, u), rs = S.right(e, u);
    const Medium* med = traces.med.data() + traces.med_off[ti];
    const size_t n_med = traces.med_off[ti + 1] - traces.med_off[ti];
    trace_vertices(st, s, ti, crossing, ids);
    if (n_med + 1 != ids.size()) fail(S.name + ": edge " + std::to_string(e) + " trace has inconsistent pieces");
    for (size_t j = 0; j < n_med; ++j) {
      const Medium& md = med[j];
      const int x = ids[j], y = ids[j + 1];
      if (x == y) fail(S.name + ": edge " + std::to_string(e) + " trace has a zero-length piece");
      const Line line{static_cast<std::uint8_t>(s), e};
      if (md.face >= 0) {
        const int ft = md.face;
        if (s == 0) {
          st.pieces.push_back({x, y, ls, ft, line});
          st.pieces.push_back({y, x, rs, ft, line});
        } else {
          st.pieces.push_back({x, y, ft, ls, line});
          st.pieces.push_back({y, x, ft, rs, line});
        }
      } else if (s == 0) {
        // Overlap with T edge md.edge: emitted once, from the A side, with both labels.
        const int lt = T.left(md.edge, md.from), rt = T.right(md.edge, md.from);
        st.pieces.push_back({x, y, ls, lt, line});
        st.pieces.push_back({y, x, rs, rt, line});
        ++st.out.stats.overlapping_pieces;
      }
    }
  }
}

// 4. Directed edge pieces, each with the cell on its left: the traces of both meshes, then
// the polygon border.
void emit_pieces(OverlayState& st) {
  size_t n_cross = 0;  // every crossing is a proper crossing point of exactly one A trace
  for (const Loc& l : st.traces[0].pts) n_cross += l.kind == Loc::kCross;
  Crossings crossing(st, n_cross);
  st.pieces.reserve(2 * (st.traces[0].med.size() + st.traces[1].med.size()) + st.bpts.size());
  emit_trace_pieces(st, 0, crossing);
  emit_trace_pieces(st, 1, crossing);
  const size_t m = st.bpts.size();
  for (size_t k = 0; k < m; ++k) {
    const BoundaryPoint& p0 = st.bpts[k];
    const BoundaryPoint& p1 = st.bpts[(k + 1) % m];
    const int x = p0.v[0] >= 0 ? st.id[0][static_cast<size_t>(p0.v[0])] : st.id[1][static_cast<size_t>(p0.v[1])];
    const int y = p1.v[0] >= 0 ? st.id[0][static_cast<size_t>(p1.v[0])] : st.id[1][static_cast<size_t>(p1.v[1])];
    const int fa = st.tri[0].ef[static_cast<size_t>(st.piece_edge[0][k])][0];
    const int fb = st.tri[1].ef[static_cast<size_t>(st.piece_edge[1][k])][0];
    st.pieces.push_back({x, y, fa, fb, Line{2, p0.side}});
  }
  for (size_t c = 0; c < st.crossing_refs.size(); ++c)
    if (st.crossing_refs[c] != 2)
      fail(st.where + ": crossing of A edge " + std::to_string(st.crossing_edges[c][0]) + " and B edge " +
           std::to_string(st.crossing_edges[c][1]) + " was found by only one of the two walks");
  st.out.vertices.resize(static_cast<size_t>(st.first_crossing) + st.crossing_edges.size());
}

// 5a. Records of the input vertices of side s (B vertices on an A vertex share its record).
void record_input_vertices(OverlayState& st, int s) {
  const Tri2& S = st.tri[s];
  const Tri2& T = st.tri[1 - s];
  PlanarOverlayStats& stats = st.out.stats;
  for (int i = 0; i < S.n_vertices; ++i) {
    const Loc& l = st.loc[s][static_cast<size_t>(i)];
    if (s == 1 && l.kind == Loc::kVertex) continue;
    PlanarVertex& pv = st.out.vertices[static_cast<size_t>(st.id[s][static_cast<size_t>(i)])];
    const SideRef own = side_ref(pv, s), other = side_ref(pv, 1 - s);
    own.v = i;
    own.tri = S.vt[static_cast<size_t>(S.vt_off[static_cast<size_t>(i)])];
    own.bary = vertex_bary(S, own.tri, i);
    pv.uv = S.p(i);
    pv.side = S.side[static_cast<size_t>(i)];
    pv.t = S.t[static_cast<size_t>(i)];
    pv.corner = S.corner[static_cast<size_t>(i)] != 0;  // B corners are always on A corners
    if (l.kind == Loc::kVertex) {
      pv.origin = MergedOrigin::kVertexAB;
      other.v = l.id;
      other.tri = T.vt[static_cast<size_t>(T.vt_off[static_cast<size_t>(l.id)])];
      other.bary = vertex_bary(T, other.tri, l.id);
      ++stats.identical_vertices;
    } else if (l.kind == Loc::kEdge) {
      pv.origin = s == 0 ? MergedOrigin::kVertexAOnEdgeB : MergedOrigin::kVertexBOnEdgeA;
      other.edge = l.id;
      other.tri = T.ef[static_cast<size_t>(l.id)][0];
      int from = st.from[s][static_cast<size_t>(i)];
      double lam = st.lam[s][static_cast<size_t>(i)];
      if (from < 0) {
        from = T.ev[static_cast<size_t>(l.id)][0];
        lam = project_param(T.p(from), T.p(T.ev[static_cast<size_t>(l.id)][1]), pv.uv);
      }
      other.bary = edge_bary(T, other.tri, l.id, from, lam);
      ++(s == 0 ? stats.a_on_b_edges : stats.b_on_a_edges);
    } else {
      pv.origin = s == 0 ? MergedOrigin::kVertexA : MergedOrigin::kVertexB;
      other.tri = l.id;
      other.bary = face_bary(T, l.id, pv.uv);
    }
  }
}

// 5b. Records of the crossings.
void record_crossings(OverlayState& st) {
  const Tri2& A = st.tri[0];
  const Tri2& B = st.tri[1];
  for (size_t c = 0; c < st.crossing_edges.size(); ++c) {
    PlanarVertex& pv = st.out.vertices[static_cast<size_t>(st.first_crossing) + c];
    const int ea = st.crossing_edges[c][0], eb = st.crossing_edges[c][1];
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
  st.out.stats.crossings = static_cast<int>(st.crossing_edges.size());
}

PlanarOverlay overlay_snapped(const PatchMap& map, int bits) {
  OverlayState st(map, bits);
  st.out.patch = map.patch;
  st.out.stats.snap_bits = bits;
  st.out.edges_a = st.tri[0].ev;
  st.out.edges_b = st.tri[1].ev;
  // 1. Boundary.
  merge_border(st, bits);
  check_triangles(st.tri[0]);
  check_triangles(st.tri[1]);
  locate_border(st);
  // 2. Locate interior vertices and trace interior edges, each mesh through the other.
  st.traces[0] = trace_all(st.tri[0], st.tri[1], st.loc[0], st.out.stats.walk_steps);
  st.traces[1] = trace_all(st.tri[1], st.tri[0], st.loc[1], st.out.stats.walk_steps);
  // 3. Overlay vertices.
  number_vertices(st);
  // 4. Directed edge pieces.
  emit_pieces(st);
  // 5. Vertex records.
  record_input_vertices(st, 0);
  record_input_vertices(st, 1);
  record_crossings(st);
  // 6. Cells: group pieces by (A face, B face), chain each group into its boundary cycle.
  triangulate_cells(st.pieces, st.tri[0], st.tri[1], st.where, st.out);
  return std::move(st.out);
}

}  // namespace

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

}  // namespace polymorph
