#pragma once
// A smooth displacement field (internal): Gaussian radial basis functions fitted to control
// points, x -> x + sum_i w_i exp(-|x - c_i|^2 / (2 beta^2)). Far from every control point the
// displacement fades to zero, so regions no control point reaches keep the rigid alignment.

#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::correspond {

class RbfWarp {
 public:
  RbfWarp() = default;  ///< the identity

  /// Fits the field so that src[i] moves near dst[i]: (K + diag(lambda)) W = dst - src, with
  /// K the kernel matrix of the centres. lambda[i] ~ 0 interpolates pair i, larger values let the
  /// field pass by (lambda is relative to the kernel's peak, 1). An empty src gives the identity.
  static RbfWarp fit(const std::vector<Vec3>& src, const std::vector<Vec3>& dst, const std::vector<double>& lambda,
                     double beta);

  Vec3 apply(const Vec3& x) const;
  /// The unit normal n after the warp at x: J^-T n with J the field's Jacobian there.
  Vec3 warp_normal(const Vec3& x, const Vec3& n) const {
    Vec3 y, m;
    apply(x, n, &y, &m);
    return m;
  }
  /// Both at once: *y = apply(x), *m = warp_normal(x, n).
  void apply(const Vec3& x, const Vec3& n, Vec3* y, Vec3* m) const;
  bool identity() const { return centers_.empty(); }

 private:
  // Flat x, y, z triples: the evaluation loop runs on plain doubles (fast in debug builds too).
  std::vector<double> centers_, weights_;
  double inv2b2_ = 0.0;   ///< 1 / (2 beta^2)
  double cutoff2_ = 0.0;  ///< squared distance beyond which a kernel is below 1e-7 (skipped)
};

}  // namespace polymorph::correspond
