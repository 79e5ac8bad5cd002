#include "polymorph/morph/attributes.h"

#include <algorithm>
#include <cmath>

#include "polymorph/core/error.h"

namespace polymorph::morph {

Vec3 MorphAttributes::normal(size_t i, double t) const {
  const Vec3 n = (1.0 - t) * normal_a[i] + t * normal_b[i];
  const double l = n.norm();
  return l > 1e-300 ? Vec3(n / l) : normal_a[i];
}
Vec4 MorphAttributes::color(size_t i, double t) const { return (1.0 - t) * color_a[i] + t * color_b[i]; }
Vec2 MorphAttributes::uv(size_t i, double t) const { return (1.0 - t) * uv_a[i] + t * uv_b[i]; }

std::vector<Vec3> vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces) {
  std::vector<Vec3> n(positions.size(), Vec3::Zero());
  for (const auto& f : faces) {
    const Vec3& a = positions[static_cast<size_t>(f[0])];
    const Vec3& b = positions[static_cast<size_t>(f[1])];
    const Vec3& c = positions[static_cast<size_t>(f[2])];
    const Vec3 w = (b - a).cross(c - a);  // length = 2 * area: area weighting
    for (int v : f) n[static_cast<size_t>(v)] += w;
  }
  for (auto& x : n) {
    const double l = x.norm();
    x = l > 1e-300 ? Vec3(x / l) : Vec3(0, 0, 1);
  }
  return n;
}

}  // namespace polymorph::morph
