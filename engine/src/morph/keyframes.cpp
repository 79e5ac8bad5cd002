// Key shapes played piecewise linearly (morph/keyframes.h).

#include "polymorph/morph/keyframes.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace polymorph::morph {

void Keyframes::locate(double time, int& k, double& u) const {
  const int last = count() - 1;
  if (last < 1) {
    k = 0, u = 0.0;
    return;
  }
  const double s = std::clamp(time, 0.0, 1.0) * last;
  k = std::min(static_cast<int>(std::floor(s)), last - 1);
  u = s - k;
}

Vec3 Keyframes::position(size_t v, double time) const {
  int k = 0;
  double u = 0.0;
  locate(time, k, u);
  const Vec3 p = keys[static_cast<size_t>(k)][v].cast<double>();
  if (count() < 2) return p;
  return (1.0 - u) * p + u * keys[static_cast<size_t>(k) + 1][v].cast<double>();
}

std::vector<Vec3> Keyframes::positions(double time) const {
  std::vector<Vec3> out(n_vertices());
  for (size_t v = 0; v < out.size(); ++v) out[v] = position(v, time);
  return out;
}

Eigen::Matrix3d rotation_of(const Vec3& v) {
  const double angle = v.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, v / angle).toRotationMatrix();
}

Vec3 keyframe_normal(const Vec3& na, const Vec3& nb, const Vec3& r, double t) {
  const Vec3 n = (1.0 - t) * (rotation_of(t * r) * na) + t * (rotation_of((t - 1.0) * r) * nb);
  const double len = n.norm();
  return len > 0.0 ? Vec3(n / len) : na;
}

}  // namespace polymorph::morph
