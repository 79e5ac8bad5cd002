// The cells of the planar overlay and their triangulation: each cell is the intersection of one
// A triangle and one B triangle (a convex polygon), assembled from the directed edge pieces
// that have it on their left and triangulated without zero-area triangles using the
// combinatorial knowledge of which cell corners lie on a common side.

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <string>

#include "planar_overlay_internal.h"
#include "polymorph/overlay/predicates.h"

namespace polymorph::overlay::detail {
namespace {

bool collinear_lines(const Line& l1, const Line& l2, const Tri2& A, const Tri2& B) {
  if (l1.type == l2.type) return l1.id == l2.id;
  if (l1.type == 2 || l2.type == 2) return false;  // interior edges never run along a side
  const Line& la = l1.type == 0 ? l1 : l2;
  const Line& lb = l1.type == 0 ? l2 : l1;
  const auto& ea = A.ev[static_cast<size_t>(la.id)];
  const auto& eb = B.ev[static_cast<size_t>(lb.id)];
  return orient2d(A.p(ea[0]), A.p(ea[1]), B.p(eb[0])) == 0 && orient2d(A.p(ea[0]), A.p(ea[1]), B.p(eb[1])) == 0;
}

// Reused buffers of the cells.
struct CellScratch {
  std::vector<int> nxt, prv;
  std::vector<int> cyc;
  std::vector<Line> lines;
  std::vector<std::uint64_t> mask;
  std::vector<char> flat;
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

// Piece indices ordered by A face (counting sort), then by (B face, first vertex) within each
// A face: the pieces of one cell are consecutive, sorted by their first vertex.
std::vector<int> order_by_cell(const std::vector<HalfPiece>& pieces, size_t nfa) {
  const size_t np = pieces.size();
  std::vector<int> order(np);
  std::vector<std::uint64_t> sub(np);  // (B face + 1, from) of each piece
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
  return order;
}

// One cell: the pieces order[g0 .. g1) (sorted by first vertex).
struct CellGroup {
  const std::vector<HalfPiece>& pieces;
  const std::vector<int>& order;
  size_t g0, g1;

  // The piece of the group starting at vertex v: -1 when none, -2 when several.
  int find_from(int v) const {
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
  }
};

// Chains the cell's pieces into its boundary cycle: vertices into scratch.cyc, the supporting
// line of the piece leaving each into scratch.lines.
template <class Where>
void chain_cell(const CellGroup& g, CellScratch& scratch, const Where& cell_name) {
  scratch.cyc.clear();
  scratch.lines.clear();
  const size_t n = g.g1 - g.g0;
  int h = g.order[g.g0];
  for (size_t k = 0; k < n; ++k) {
    const HalfPiece& hp = g.pieces[static_cast<size_t>(h)];
    scratch.cyc.push_back(hp.from);
    scratch.lines.push_back(hp.line);
    const int nh = g.find_from(hp.to);
    if (nh < 0) fail(cell_name() + ": its border is not a simple cycle");
    h = nh;
  }
  if (h != g.order[g.g0]) fail(cell_name() + ": its border is not one cycle");
}

// Side membership masks of the cycle's vertices into scratch.mask: a vertex starts a new side
// unless its two pieces are collinear.
template <class Where>
void side_masks(const Tri2& A, const Tri2& B, CellScratch& scratch, const Where& cell_name) {
  const size_t n = scratch.cyc.size();
  const std::vector<Line>& lines = scratch.lines;
  std::vector<char>& flat = scratch.flat;
  std::vector<std::uint64_t>& mask = scratch.mask;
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
}

}  // namespace

void triangulate_cells(const std::vector<HalfPiece>& pieces, const Tri2& A, const Tri2& B, const std::string& where,
                       PlanarOverlay& out) {
  const size_t np = pieces.size();
  const size_t nfa = A.tri.size();
  for (const HalfPiece& h : pieces)
    if (h.fa < -1 || h.fa >= static_cast<int>(nfa) || h.fb < -1 || h.fb >= static_cast<int>(B.tri.size()) || h.from < 0)
      fail(where + ": an edge piece names a face or vertex out of range");
  const std::vector<int> order = order_by_cell(pieces, nfa);
  auto same_cell = [&](int x, int y) {
    return pieces[static_cast<size_t>(x)].fa == pieces[static_cast<size_t>(y)].fa && pieces[static_cast<size_t>(x)].fb == pieces[static_cast<size_t>(y)].fb;
  };
  CellScratch scratch;
  out.triangles.reserve(np);
  for (size_t g0 = 0; g0 < order.size();) {
    size_t g1 = g0;
    while (g1 < order.size() && same_cell(order[g0], order[g1])) ++g1;
    const HalfPiece& first = pieces[static_cast<size_t>(order[g0])];
    const auto cell_name = [&] {
      return where + " cell (A triangle " + std::to_string(first.fa) + ", B triangle " + std::to_string(first.fb) + ")";
    };
    if (first.fa < 0 || first.fb < 0) fail(cell_name() + ": an edge piece has the outside on its left");
    if (g1 - g0 < 3) fail(cell_name() + ": has fewer than 3 sides");
    chain_cell(CellGroup{pieces, order, g0, g1}, scratch, cell_name);
    side_masks(A, B, scratch, cell_name);
    triangulate_cell(scratch.cyc, scratch.mask, out.vertices, out.triangles, scratch, cell_name);
    out.triangle_a.resize(out.triangles.size(), first.fa);
    out.triangle_b.resize(out.triangles.size(), first.fb);
    ++out.stats.cells;
    g0 = g1;
  }
}

}  // namespace polymorph::overlay::detail
