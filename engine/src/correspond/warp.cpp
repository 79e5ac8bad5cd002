// Gaussian RBF displacement field (warp.h).

#include "warp.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/LU>

namespace polymorph::correspond {

RbfWarp RbfWarp::fit(const std::vector<Vec3>& src, const std::vector<Vec3>& dst, const std::vector<double>& lambda,
                     double beta) {
  RbfWarp w;
  const size_t n = src.size();
  if (n == 0 || !(beta > 0.0)) return w;
  w.inv2b2_ = 1.0 / (2.0 * beta * beta);
  w.cutoff2_ = 16.1 / w.inv2b2_;  // exp(-16.1) ~ 1e-7
  Eigen::MatrixXd k(n, n);
  Eigen::MatrixXd d(n, 3);
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i; j < n; ++j) {
      const double v = std::exp(-(src[i] - src[j]).squaredNorm() * w.inv2b2_);
      k(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = v;
      k(static_cast<Eigen::Index>(j), static_cast<Eigen::Index>(i)) = v;
    }
    // A tiny floor keeps the system positive definite when two centres coincide.
    k(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(i)) += std::max(lambda[i], 1e-9);
    d.row(static_cast<Eigen::Index>(i)) = (dst[i] - src[i]).transpose();
  }
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(k);
  Eigen::MatrixXd sol;
  if (ldlt.info() == Eigen::Success) sol = ldlt.solve(d);
  if (sol.size() == 0 || !sol.allFinite()) sol = k.fullPivLu().solve(d);
  if (!sol.allFinite()) return RbfWarp{};
  w.centers_.resize(3 * n);
  w.weights_.resize(3 * n);
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      w.centers_[3 * i + static_cast<size_t>(k)] = src[i][k];
      w.weights_[3 * i + static_cast<size_t>(k)] = sol(static_cast<Eigen::Index>(i), k);
    }
  return w;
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
