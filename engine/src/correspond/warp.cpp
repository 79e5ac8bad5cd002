// Gaussian RBF displacement field (warp.h).

#include "warp.h"

#include <algorithm>
#include <cmath>

namespace polymorph::correspond {

namespace {

// Solves K W = D in place (K: n x n symmetric positive definite, row-major, lower triangle used;
// D: n x 3, overwritten by W) by Cholesky on plain doubles. False when K is not positive definite.
bool cholesky_solve(std::vector<double>& k, std::vector<double>& d, size_t n) {
  for (size_t j = 0; j < n; ++j) {
    double* kj = &k[j * n];
    double diag = kj[j];
    for (size_t m = 0; m < j; ++m) diag -= kj[m] * kj[m];
    if (!(diag > 0.0)) return false;
    const double l = std::sqrt(diag);
    kj[j] = l;
    for (size_t i = j + 1; i < n; ++i) {
      double* ki = &k[i * n];
      double v = ki[j];
      for (size_t m = 0; m < j; ++m) v -= ki[m] * kj[m];
      ki[j] = v / l;
    }
  }
  for (size_t c = 0; c < 3; ++c) {
    for (size_t i = 0; i < n; ++i) {  // L y = d
      double v = d[3 * i + c];
      for (size_t m = 0; m < i; ++m) v -= k[i * n + m] * d[3 * m + c];
      d[3 * i + c] = v / k[i * n + i];
    }
    for (size_t i = n; i-- > 0;) {  // L^T w = y
      double v = d[3 * i + c];
      for (size_t m = i + 1; m < n; ++m) v -= k[m * n + i] * d[3 * m + c];
      d[3 * i + c] = v / k[i * n + i];
    }
  }
  return true;
}

}  // namespace

RbfWarp RbfWarp::fit(const std::vector<Vec3>& src, const std::vector<Vec3>& dst, const std::vector<double>& lambda,
                     double beta) {
  RbfWarp w;
  const size_t n = src.size();
  if (n == 0 || !(beta > 0.0)) return w;
  w.inv2b2_ = 1.0 / (2.0 * beta * beta);
  w.cutoff2_ = 16.1 / w.inv2b2_;  // exp(-16.1) ~ 1e-7
  std::vector<double> k(n * n), d(3 * n);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < i; ++j) {
      const double d0 = src[i][0] - src[j][0], d1 = src[i][1] - src[j][1], d2 = src[i][2] - src[j][2];
      k[i * n + j] = std::exp(-(d0 * d0 + d1 * d1 + d2 * d2) * w.inv2b2_);
    }
    for (size_t c = 0; c < 3; ++c) d[3 * i + c] = dst[i][static_cast<Eigen::Index>(c)] - src[i][static_cast<Eigen::Index>(c)];
  }
  // The kernel is positive definite for distinct centres; the diagonal term (at least a tiny
  // floor, raised when the factorization still fails: coinciding centres) keeps it so.
  for (double floor = 1e-9; floor < 1.0; floor *= 100.0) {
    std::vector<double> kk = k, dd = d;
    for (size_t i = 0; i < n; ++i) kk[i * n + i] = 1.0 + std::max(lambda[i], floor);
    if (!cholesky_solve(kk, dd, n)) continue;
    bool finite = true;
    for (double v : dd) finite = finite && std::isfinite(v);
    if (!finite) continue;
    w.centers_.resize(3 * n);
    w.weights_ = std::move(dd);
    for (size_t i = 0; i < n; ++i)
      for (size_t c = 0; c < 3; ++c) w.centers_[3 * i + c] = src[i][static_cast<Eigen::Index>(c)];
    return w;
  }
  return RbfWarp{};
}

Vec3 RbfWarp::apply(const Vec3& x) const {
  const double x0 = x[0], x1 = x[1], x2 = x[2];
  double y0 = x0, y1 = x1, y2 = x2;
  const double* c = centers_.data();
  const double* w = weights_.data();
  for (size_t i = 0, n = centers_.size(); i < n; i += 3) {
    const double d0 = x0 - c[i], d1 = x1 - c[i + 1], d2 = x2 - c[i + 2];
    const double r2 = d0 * d0 + d1 * d1 + d2 * d2;
    if (r2 > cutoff2_) continue;
    const double k = std::exp(-r2 * inv2b2_);
    y0 += k * w[i];
    y1 += k * w[i + 1];
    y2 += k * w[i + 2];
  }
  return Vec3(y0, y1, y2);
}

void RbfWarp::apply(const Vec3& x, const Vec3& n, Vec3* y, Vec3* m) const {
  const double x0 = x[0], x1 = x[1], x2 = x[2];
  double y0 = x0, y1 = x1, y2 = x2;
  double j[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major Jacobian of x -> y
  const double* c = centers_.data();
  const double* w = weights_.data();
  for (size_t i = 0, cnt = centers_.size(); i < cnt; i += 3) {
    const double d[3] = {x0 - c[i], x1 - c[i + 1], x2 - c[i + 2]};
    const double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if (r2 > cutoff2_) continue;
    const double k = std::exp(-r2 * inv2b2_);
    y0 += k * w[i];
    y1 += k * w[i + 1];
    y2 += k * w[i + 2];
    // d/dx of w exp(-r^2 c) = w (-2 c exp(-r^2 c)) d^T
    const double g = -2.0 * inv2b2_ * k;
    for (int r = 0; r < 3; ++r)
      for (int q = 0; q < 3; ++q) j[3 * r + q] += g * w[i + static_cast<size_t>(r)] * d[q];
  }
  *y = Vec3(y0, y1, y2);
  // J^-T n is the cofactor matrix times n over det J; the cofactor keeps the orientation where
  // the field folds (det < 0), so it is used directly.
  const Vec3 r0(j[0], j[1], j[2]), r1(j[3], j[4], j[5]), r2(j[6], j[7], j[8]);
  const Vec3 t(r1.cross(r2).dot(n), r2.cross(r0).dot(n), r0.cross(r1).dot(n));
  const double len = t.norm();
  *m = len > 1e-300 ? Vec3(t / len) : n;
}

}  // namespace polymorph::correspond
