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
  w.cutoff2_ = 27.7 / w.inv2b2_;  // exp(-27.7) ~ 1e-12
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
  w.centers_ = src;
  w.weights_.resize(n);
  for (size_t i = 0; i < n; ++i) w.weights_[i] = sol.row(static_cast<Eigen::Index>(i)).transpose();
  return w;
}

Vec3 RbfWarp::apply(const Vec3& x) const {
  Vec3 out = x;
  for (size_t i = 0; i < centers_.size(); ++i) {
    const double r2 = (x - centers_[i]).squaredNorm();
    if (r2 > cutoff2_) continue;
    out += std::exp(-r2 * inv2b2_) * weights_[i];
  }
  return out;
}

Vec3 RbfWarp::warp_normal(const Vec3& x, const Vec3& n) const {
  Eigen::Matrix3d j = Eigen::Matrix3d::Identity();
  for (size_t i = 0; i < centers_.size(); ++i) {
    const Vec3 dx = x - centers_[i];
    const double r2 = dx.squaredNorm();
    if (r2 > cutoff2_) continue;
    // d/dx of w exp(-r^2 k) = w (-2 k exp(-r^2 k)) dx^T
    j += (-2.0 * inv2b2_ * std::exp(-r2 * inv2b2_)) * weights_[i] * dx.transpose();
  }
  const double det = j.determinant();
  Vec3 m = std::abs(det) > 1e-12 ? Vec3(j.inverse().transpose() * n) : n;
  if (det < 0.0) m = -m;  // a folded field turns the surface inside out there
  const double len = m.norm();
  return len > 0.0 ? Vec3(m / len) : n;
}

}  // namespace polymorph::correspond
