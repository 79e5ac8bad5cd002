// Closest-point queries on meshes and point sets (spatial.h).

#include "spatial.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace polymorph::correspond {

namespace {

constexpr int kLeafSize = 4;

double box_dist2(const double* lo, const double* hi, const double* p) {
  double d = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double e = p[k] < lo[k] ? lo[k] - p[k] : (p[k] > hi[k] ? p[k] - hi[k] : 0.0);
    d += e * e;
  }
  return d;
}

double dot3(const double* x, const double* y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; }

// The closest point q of triangle (a, b, c) to p (the Voronoi regions of its corners, edges and
// interior in turn) and its barycentric coordinates w.
void closest_point(const double* p, const double* a, const double* b, const double* c, double* q, double* w) {
  const double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ac[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
  const double ap[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  auto out = [&](double u, double v, double t) {
    w[0] = u, w[1] = v, w[2] = t;
    for (int k = 0; k < 3; ++k) q[k] = u * a[k] + v * b[k] + t * c[k];
  };
  const double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
  if (d1 <= 0 && d2 <= 0) return out(1, 0, 0);
  const double bp[3] = {p[0] - b[0], p[1] - b[1], p[2] - b[2]};
  const double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
  if (d3 >= 0 && d4 <= d3) return out(0, 1, 0);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double t = d1 / (d1 - d3);
    return out(1 - t, t, 0);
  }
  const double cp[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
  const double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
  if (d6 >= 0 && d5 <= d6) return out(0, 0, 1);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double t = d2 / (d2 - d6);
    return out(1 - t, 0, t);
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return out(0, 1 - t, t);
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) return out(1, 0, 0);  // degenerate: a corner
  const double v = vb / denom, t = vc / denom;
  out(1 - v - t, v, t);
}

}  // namespace

TriangleTree::TriangleTree(const SurfaceMesh& mesh, const std::vector<Vec3>& positions) {
  const size_t nf = mesh.n_faces();
  normals_.resize(nf);
  std::vector<Vec3> centroids(nf);
  for (size_t f = 0; f < nf; ++f) {
    const auto vs = mesh.vertices(Face(static_cast<int>(f)));
    const Vec3 &p0 = positions[static_cast<size_t>(vs[0].idx())], &p1 = positions[static_cast<size_t>(vs[1].idx())],
               &p2 = positions[static_cast<size_t>(vs[2].idx())];
    const Vec3 n = (p1 - p0).cross(p2 - p0);
    const double len = n.norm();
    normals_[f] = len > 0 ? Vec3(n / len) : Vec3::Zero();
    centroids[f] = (p0 + p1 + p2) / 3.0;
  }
  order_.resize(nf);
  std::iota(order_.begin(), order_.end(), 0);
  if (nf == 0) return;
  build(centroids);
  corners_.resize(9 * nf);
  slot_normals_.resize(3 * nf);
  for (size_t i = 0; i < nf; ++i) {
    const int f = order_[i];
    const auto vs = mesh.vertices(Face(f));
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = positions[static_cast<size_t>(vs[static_cast<size_t>(k)].idx())];
      for (int c = 0; c < 3; ++c) corners_[9 * i + static_cast<size_t>(3 * k + c)] = p[c];
      slot_normals_[3 * i + static_cast<size_t>(k)] = normals_[static_cast<size_t>(f)][k];
    }
  }
  fit_boxes();
}

// Splits the faces into nodes_ (node 0 is the root) by their centroids, reordering order_; the
// boxes come later (fit_boxes).
void TriangleTree::build(std::vector<Vec3>& centroids) {
  // Iterative over an explicit stack: deep trees on large meshes must not overflow the C++ stack.
  struct Task {
    int node, begin, end;
  };
  nodes_.reserve(2 * order_.size() / kLeafSize + 2);
  nodes_.emplace_back();
  std::vector<Task> stack{{0, 0, static_cast<int>(order_.size())}};
  while (!stack.empty()) {
    const Task t = stack.back();
    stack.pop_back();
    Vec3 clo = Vec3::Constant(std::numeric_limits<double>::infinity()), chi = -clo;
    for (int i = t.begin; i < t.end; ++i) {
      clo = clo.cwiseMin(centroids[static_cast<size_t>(order_[static_cast<size_t>(i)])]);
      chi = chi.cwiseMax(centroids[static_cast<size_t>(order_[static_cast<size_t>(i)])]);
    }
    nodes_[static_cast<size_t>(t.node)].first = t.begin;
    nodes_[static_cast<size_t>(t.node)].count = t.end - t.begin;
    if (t.end - t.begin <= kLeafSize) continue;
    int axis = 0;
    const Vec3 ext = chi - clo;
    if (ext[1] > ext[axis]) axis = 1;
    if (ext[2] > ext[axis]) axis = 2;
    const int mid = (t.begin + t.end) / 2;
    std::nth_element(order_.begin() + t.begin, order_.begin() + mid, order_.begin() + t.end,
                     [&](int x, int y) { return centroids[static_cast<size_t>(x)][axis] < centroids[static_cast<size_t>(y)][axis]; });
    const int left = static_cast<int>(nodes_.size());
    nodes_[static_cast<size_t>(t.node)].first = left;
    nodes_[static_cast<size_t>(t.node)].count = 0;
    nodes_.emplace_back();
    nodes_.emplace_back();
    stack.push_back({left, t.begin, mid});
    stack.push_back({left + 1, mid, t.end});
  }
}

void TriangleTree::fit_boxes() {
  // Bottom-up: children always come after their parent.
  for (size_t i = nodes_.size(); i-- > 0;) {
    Node& n = nodes_[i];
    for (int k = 0; k < 3; ++k) n.lo[k] = std::numeric_limits<double>::infinity(), n.hi[k] = -n.lo[k];
    if (n.count > 0) {
      for (size_t j = 9 * static_cast<size_t>(n.first); j < 9 * static_cast<size_t>(n.first + n.count); ++j) {
        const int k = static_cast<int>(j % 3);
        n.lo[k] = std::min(n.lo[k], corners_[j]);
        n.hi[k] = std::max(n.hi[k], corners_[j]);
      }
      continue;
    }
    for (int c = n.first; c <= n.first + 1; ++c)
      for (int k = 0; k < 3; ++k) {
        n.lo[k] = std::min(n.lo[k], nodes_[static_cast<size_t>(c)].lo[k]);
        n.hi[k] = std::max(n.hi[k], nodes_[static_cast<size_t>(c)].hi[k]);
      }
  }
}

SurfaceHit TriangleTree::closest_filtered(const Vec3& pv, const Vec3* normal, double min_dot) const {
  SurfaceHit best;
  best.dist2 = std::numeric_limits<double>::infinity();
  if (nodes_.empty()) return best;
  const double p[3] = {pv[0], pv[1], pv[2]};
  const double nq[3] = {normal ? (*normal)[0] : 0.0, normal ? (*normal)[1] : 0.0, normal ? (*normal)[2] : 0.0};
  struct Entry {
    int node;
    double d2;
  };
  Entry stack[128];
  int top = 0;
  stack[top++] = {0, box_dist2(nodes_[0].lo, nodes_[0].hi, p)};
  int best_slot = -1;
  double best_q[3] = {0, 0, 0}, best_w[3] = {0, 0, 0};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 >= best.dist2) continue;
    const Node& n = nodes_[static_cast<size_t>(e.node)];
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        const size_t s = static_cast<size_t>(i);
        if (normal && dot3(&slot_normals_[3 * s], nq) < min_dot) continue;
        const double* c = &corners_[9 * s];
        double q[3], w[3];
        closest_point(p, c, c + 3, c + 6, q, w);
        const double d2 = (q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) + (q[2] - p[2]) * (q[2] - p[2]);
        if (d2 < best.dist2) {
          best.dist2 = d2;
          best_slot = i;
          for (int k = 0; k < 3; ++k) best_q[k] = q[k], best_w[k] = w[k];
        }
      }
      continue;
    }
    const int l = n.first, r = n.first + 1;
    const double dl = box_dist2(nodes_[static_cast<size_t>(l)].lo, nodes_[static_cast<size_t>(l)].hi, p);
    const double dr = box_dist2(nodes_[static_cast<size_t>(r)].lo, nodes_[static_cast<size_t>(r)].hi, p);
    // Push the farther child first so the nearer one is visited next.
    const int near = dl < dr ? l : r, far = dl < dr ? r : l;
    const double dn = std::min(dl, dr), df = std::max(dl, dr);
    if (df < best.dist2 && top < 128) stack[top++] = {far, df};
    if (dn < best.dist2 && top < 128) stack[top++] = {near, dn};
  }
  if (best_slot < 0) {
    best.dist2 = 0.0;
    return best;
  }
  best.face = order_[static_cast<size_t>(best_slot)];
  best.point = Vec3(best_q[0], best_q[1], best_q[2]);
  best.bary = Vec3(best_w[0], best_w[1], best_w[2]);
  return best;
}

PointTree::PointTree(const std::vector<Vec3>& points) {
  const size_t n = points.size();
  index_.resize(n);
  std::iota(index_.begin(), index_.end(), 0);
  axis_.assign(n, 0);
  std::vector<Vec3> pts = points;
  build(pts, 0, static_cast<int>(n));
  xyz_.resize(3 * n);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) xyz_[3 * i + static_cast<size_t>(k)] = points[static_cast<size_t>(index_[i])][k];
}

// Sorts index_[begin, end) into an implicit k-d tree (pts[i] is the point of original index i).
void PointTree::build(std::vector<Vec3>& pts, int begin, int end) {
  if (end - begin <= 1) return;
  double lo[3], hi[3];
  for (int k = 0; k < 3; ++k) lo[k] = std::numeric_limits<double>::infinity(), hi[k] = -lo[k];
  for (int i = begin; i < end; ++i) {
    const double* q = pts[static_cast<size_t>(index_[static_cast<size_t>(i)])].data();
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], q[k]), hi[k] = std::max(hi[k], q[k]);
  }
  int axis = 0;  // the axis of largest spread
  if (hi[1] - lo[1] > hi[axis] - lo[axis]) axis = 1;
  if (hi[2] - lo[2] > hi[axis] - lo[axis]) axis = 2;
  const int mid = (begin + end) / 2;
  const Vec3* data = pts.data();
  std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
                   [data, axis](int x, int y) { return data[x].data()[axis] < data[y].data()[axis]; });
  axis_[static_cast<size_t>(mid)] = static_cast<std::uint8_t>(axis);
  build(pts, begin, mid);
  build(pts, mid + 1, end);
}

int PointTree::nearest(const Vec3& pv, double* dist2) const {
  if (index_.empty()) return -1;
  const double p[3] = {pv[0], pv[1], pv[2]};
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  // Ranges still to visit, each with the squared distance of its splitting plane (a lower bound).
  struct Range {
    int begin, end;
    double bound;
  };
  Range stack[64];
  int top = 0;
  stack[top++] = {0, static_cast<int>(index_.size()), 0.0};
  while (top > 0) {
    Range r = stack[--top];
    if (r.bound >= best_d2) continue;
    while (r.end > r.begin) {
      const int mid = (r.begin + r.end) / 2;
      const double* q = &xyz_[3 * static_cast<size_t>(mid)];
      const double d0 = q[0] - p[0], d1 = q[1] - p[1], d2 = q[2] - p[2];
      const double d = d0 * d0 + d1 * d1 + d2 * d2;
      if (d < best_d2) {
        best_d2 = d;
        best = mid;
      }
      if (r.end - r.begin == 1) break;
      const int axis = axis_[static_cast<size_t>(mid)];
      const double diff = p[axis] - q[axis];
      // Descend into the near side now; the far side waits with the plane's distance as bound.
      if (top < 64) stack[top++] = diff < 0 ? Range{mid + 1, r.end, diff * diff} : Range{r.begin, mid, diff * diff};
      if (diff < 0) r.end = mid;
      else r.begin = mid + 1;
    }
  }
  if (dist2) *dist2 = best_d2;
  return index_[static_cast<size_t>(best)];
}

}  // namespace polymorph::correspond
