// Closest-point queries on meshes and point sets (spatial.h).

#include "spatial.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace polymorph::correspond {

Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c, Vec3* bary) {
  // Voronoi regions of the triangle's vertices, edges and interior, tested in turn.
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  auto out = [&](double u, double v, double w) {
    if (bary) *bary = Vec3(u, v, w);
    return Vec3(u * a + v * b + w * c);
  };
  if (d1 <= 0 && d2 <= 0) return out(1, 0, 0);
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return out(0, 1, 0);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double t = d1 / (d1 - d3);
    return out(1 - t, t, 0);
  }
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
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
  const double v = vb / denom, w = vc / denom;
  return out(1 - v - w, v, w);
}

namespace {

constexpr int kLeafSize = 4;

Eigen::Vector3f round_down(const Vec3& v) {
  Eigen::Vector3f f = v.cast<float>();
  for (int k = 0; k < 3; ++k)
    if (static_cast<double>(f[k]) > v[k]) f[k] = std::nextafter(f[k], -std::numeric_limits<float>::infinity());
  return f;
}
Eigen::Vector3f round_up(const Vec3& v) {
  Eigen::Vector3f f = v.cast<float>();
  for (int k = 0; k < 3; ++k)
    if (static_cast<double>(f[k]) < v[k]) f[k] = std::nextafter(f[k], std::numeric_limits<float>::infinity());
  return f;
}

double box_dist2(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Vec3& p) {
  double d = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double l = lo[k], h = hi[k];
    const double e = p[k] < l ? l - p[k] : (p[k] > h ? p[k] - h : 0.0);
    d += e * e;
  }
  return d;
}

}  // namespace

TriangleTree::TriangleTree(const SurfaceMesh& mesh, const std::vector<Vec3>& positions) {
  const size_t nf = mesh.n_faces();
  tris_.resize(nf);
  normals_.resize(nf);
  std::vector<Vec3> centroids(nf);
  for (size_t f = 0; f < nf; ++f) {
    const auto vs = mesh.vertices(Face(static_cast<int>(f)));
    for (int k = 0; k < 3; ++k) tris_[f][static_cast<size_t>(k)] = positions[static_cast<size_t>(vs[static_cast<size_t>(k)].idx())];
    const auto& t = tris_[f];
    const Vec3 n = (t[1] - t[0]).cross(t[2] - t[0]);
    const double len = n.norm();
    normals_[f] = len > 0 ? Vec3(n / len) : Vec3::Zero();
    centroids[f] = (t[0] + t[1] + t[2]) / 3.0;
  }
  order_.resize(nf);
  std::iota(order_.begin(), order_.end(), 0);
  if (nf == 0) return;
  nodes_.reserve(2 * nf / kLeafSize + 2);
  nodes_.emplace_back();
  build(0, static_cast<int>(nf), centroids);
}

// Builds the tree over order_[begin, end) into nodes_ (node 0 is the root).
void TriangleTree::build(int begin, int end, std::vector<Vec3>& centroids) {
  // Iterative over an explicit stack: deep trees on large meshes must not overflow the C++ stack.
  struct Task {
    int node, begin, end;
  };
  std::vector<Task> stack{{0, begin, end}};
  while (!stack.empty()) {
    const Task t = stack.back();
    stack.pop_back();
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    Vec3 clo = lo, chi = hi;
    for (int i = t.begin; i < t.end; ++i) {
      const int f = order_[static_cast<size_t>(i)];
      for (const Vec3& c : tris_[static_cast<size_t>(f)]) lo = lo.cwiseMin(c), hi = hi.cwiseMax(c);
      clo = clo.cwiseMin(centroids[static_cast<size_t>(f)]);
      chi = chi.cwiseMax(centroids[static_cast<size_t>(f)]);
    }
    Node& n = nodes_[static_cast<size_t>(t.node)];
    n.lo = round_down(lo);
    n.hi = round_up(hi);
    if (t.end - t.begin <= kLeafSize) {
      n.first = t.begin;
      n.count = t.end - t.begin;
      continue;
    }
    int axis = 0;
    const Vec3 ext = chi - clo;
    if (ext[1] > ext[axis]) axis = 1;
    if (ext[2] > ext[axis]) axis = 2;
    const int mid = (t.begin + t.end) / 2;
    std::nth_element(order_.begin() + t.begin, order_.begin() + mid, order_.begin() + t.end,
                     [&](int x, int y) { return centroids[static_cast<size_t>(x)][axis] < centroids[static_cast<size_t>(y)][axis]; });
    const int left = static_cast<int>(nodes_.size());
    n.first = left;
    n.count = 0;
    nodes_.emplace_back();  // invalidates n
    nodes_.emplace_back();
    stack.push_back({left, t.begin, mid});
    stack.push_back({left + 1, mid, t.end});
  }
}

SurfaceHit TriangleTree::closest_filtered(const Vec3& p, const Vec3* normal, double min_dot) const {
  SurfaceHit best;
  best.dist2 = std::numeric_limits<double>::infinity();
  if (nodes_.empty()) return best;
  struct Entry {
    int node;
    double d2;
  };
  Entry stack[128];
  int top = 0;
  stack[top++] = {0, box_dist2(nodes_[0].lo, nodes_[0].hi, p)};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 >= best.dist2) continue;
    const Node& n = nodes_[static_cast<size_t>(e.node)];
    if (n.count > 0) {
      for (int i = n.first; i < n.first + n.count; ++i) {
        const int f = order_[static_cast<size_t>(i)];
        if (normal && normals_[static_cast<size_t>(f)].dot(*normal) < min_dot) continue;
        const auto& t = tris_[static_cast<size_t>(f)];
        Vec3 bary;
        const Vec3 q = closest_on_triangle(p, t[0], t[1], t[2], &bary);
        const double d2 = (q - p).squaredNorm();
        if (d2 < best.dist2) {
          best.dist2 = d2;
          best.face = f;
          best.point = q;
          best.bary = bary;
        }
      }
      continue;
    }
    const int l = n.first, r = n.first + 1;
    double dl = box_dist2(nodes_[static_cast<size_t>(l)].lo, nodes_[static_cast<size_t>(l)].hi, p);
    double dr = box_dist2(nodes_[static_cast<size_t>(r)].lo, nodes_[static_cast<size_t>(r)].hi, p);
    // Push the farther child first so the nearer one is visited next.
    if (dl < dr) {
      if (dr < best.dist2 && top < 128) stack[top++] = {r, dr};
      if (dl < best.dist2 && top < 128) stack[top++] = {l, dl};
    } else {
      if (dl < best.dist2 && top < 128) stack[top++] = {l, dl};
      if (dr < best.dist2 && top < 128) stack[top++] = {r, dr};
    }
  }
  if (!best.found()) best.dist2 = 0.0;
  return best;
}

PointTree::PointTree(std::vector<Vec3> points) : points_(std::move(points)) {
  index_.resize(points_.size());
  std::iota(index_.begin(), index_.end(), 0);
  axis_.assign(points_.size(), 0);
  build(0, static_cast<int>(points_.size()));
  // Store the points in tree order so the search reads them without indirection.
  std::vector<Vec3> ordered(points_.size());
  for (size_t i = 0; i < index_.size(); ++i) ordered[i] = points_[static_cast<size_t>(index_[i])];
  points_.swap(ordered);
}

void PointTree::build(int begin, int end) {
  if (end - begin <= 1) return;
  // The axis of largest spread.
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int i = begin; i < end; ++i) {
    const Vec3& q = points_[static_cast<size_t>(index_[static_cast<size_t>(i)])];
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  int axis = 0;
  const Vec3 ext = hi - lo;
  if (ext[1] > ext[axis]) axis = 1;
  if (ext[2] > ext[axis]) axis = 2;
  const int mid = (begin + end) / 2;
  std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end, [&](int x, int y) {
    return points_[static_cast<size_t>(x)][axis] < points_[static_cast<size_t>(y)][axis];
  });
  axis_[static_cast<size_t>(mid)] = static_cast<std::uint8_t>(axis);
  build(begin, mid);
  build(mid + 1, end);
}

void PointTree::search(int begin, int end, const Vec3& p, int& best, double& best_d2) const {
  while (end > begin) {
    const int mid = (begin + end) / 2;
    const Vec3& q = points_[static_cast<size_t>(mid)];
    const double d2 = (q - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = mid;
    }
    if (end - begin == 1) return;
    const int axis = axis_[static_cast<size_t>(mid)];
    const double diff = p[axis] - q[axis];
    const int near_b = diff < 0 ? begin : mid + 1, near_e = diff < 0 ? mid : end;
    const int far_b = diff < 0 ? mid + 1 : begin, far_e = diff < 0 ? end : mid;
    search(near_b, near_e, p, best, best_d2);
    if (diff * diff >= best_d2) return;
    begin = far_b;
    end = far_e;
  }
}

int PointTree::nearest(const Vec3& p, double* dist2) const {
  if (points_.empty()) return -1;
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  search(0, static_cast<int>(points_.size()), p, best, best_d2);
  if (dist2) *dist2 = best_d2;
  return index_[static_cast<size_t>(best)];
}

}  // namespace polymorph::correspond
