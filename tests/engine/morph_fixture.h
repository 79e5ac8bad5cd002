#pragma once
// A merged mesh built by hand for the morph and export tests, until the overlay produces real
// ones: the subdivided sphere on A, a deformation of it on B (same connectivity), the octahedral
// net (6 features on the axes, 12 chains along the coordinate planes, 8 octant patches).

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "fixtures.h"
#include "polymorph/overlay/merged_mesh.h"

namespace polymorph::test {

/// B's shape: an ellipsoid-ish squash, a twist about z and a shift (smooth and one-to-one).
inline Vec3 deform(const Vec3& p) {
  const double ang = 0.6 * p.z();
  const double c = std::cos(ang), s = std::sin(ang);
  const Vec3 q(1.6 * p.x(), 0.8 * p.y(), 1.1 * p.z() + 0.2 * p.x() * p.x());
  return Vec3(c * q.x() - s * q.y(), s * q.x() + c * q.y(), q.z()) + Vec3(0.3, -0.2, 0.5);
}

/// Feature index of axis vertex: 0:+x 1:-x 2:+y 3:-y 4:+z 5:-z (as octahedron_data()).
inline int axis_feature(int axis, int sign) { return 2 * axis + (sign > 0 ? 0 : 1); }

struct SphereMorph {
  io::MeshData data_a, data_b;  ///< same connectivity; B = deform(A)
  SurfaceMesh mesh_a, mesh_b;   ///< the inputs the merged mesh's on_a / on_b refer to
  MergedMesh merged;
};

/// `levels` of subdivision (8 * 4^levels faces). Roles follow the octahedral net exactly.
inline SphereMorph sphere_morph(int levels, Vec3 (*shape_b)(const Vec3&) = &deform) {
  SphereMorph s;
  s.data_a = sphere_data(levels);
  s.data_b = s.data_a;
  for (auto& p : s.data_b.positions) p = shape_b(p);
  MergedMesh& m = s.merged;
  const size_t n = s.data_a.positions.size();
  m.pos_a = s.data_a.positions;
  m.pos_b = s.data_b.positions;
  m.origin.assign(n, MergedOrigin::kVertexAB);
  m.vertex_a.resize(n);
  m.vertex_b.resize(n);
  m.uv.assign(n, Vec2::Zero());
  m.feature.assign(n, -1);
  m.chain.assign(n, -1);
  m.chain_t.assign(n, 0.0);
  m.patch.assign(n, -1);
  // Chains: every pair of features on different axes, in a fixed order.
  std::map<std::pair<int, int>, int> chain_of;
  for (int f = 0; f < 6; ++f)
    for (int g = f + 1; g < 6; ++g)
      if (f / 2 != g / 2) {
        chain_of[{f, g}] = static_cast<int>(m.chain_ends.size());
        m.chain_ends.push_back({f, g});
      }
  auto sgn = [](double x) { return x > 0 ? 1 : -1; };
  const double eps = 1e-12;
  auto octant = [&](const Vec3& p) { return (p.x() > 0 ? 1 : 0) + (p.y() > 0 ? 2 : 0) + (p.z() > 0 ? 4 : 0); };
  for (size_t v = 0; v < n; ++v) {
    m.vertex_a[v] = m.vertex_b[v] = static_cast<int>(v);
    const Vec3& p = m.pos_a[v];
    int zeros = 0;
    for (int k = 0; k < 3; ++k) zeros += std::abs(p[k]) < eps;
    if (zeros == 2) {
      for (int k = 0; k < 3; ++k)
        if (std::abs(p[k]) > eps) m.feature[v] = axis_feature(k, sgn(p[k]));
    } else if (zeros == 1) {
      int zero_axis = 0;
      for (int k = 0; k < 3; ++k)
        if (std::abs(p[k]) < eps) zero_axis = k;
      const int k1 = (zero_axis + 1) % 3, k2 = (zero_axis + 2) % 3;
      int f = axis_feature(k1, sgn(p[k1])), g = axis_feature(k2, sgn(p[k2]));
      if (f > g) std::swap(f, g);
      m.chain[v] = chain_of.at({f, g});
      // angle from feature f's axis
      const int kf = f / 2;
      m.chain_t[v] = std::acos(std::clamp(std::abs(p[kf]) / p.norm(), -1.0, 1.0));
    } else {
      m.patch[v] = octant(p);
    }
  }
  m.faces = s.data_a.triangles;
  for (const auto& f : m.faces) {
    const Vec3 c = (m.pos_a[static_cast<size_t>(f[0])] + m.pos_a[static_cast<size_t>(f[1])] + m.pos_a[static_cast<size_t>(f[2])]) / 3.0;
    m.face_patch.push_back(octant(c));
  }
  // Points on the inputs: every merged vertex is an input vertex (a corner of some face).
  s.mesh_a = mesh_of(s.data_a);
  s.mesh_b = mesh_of(s.data_b);
  m.on_a.resize(n);
  for (size_t f = 0; f < s.mesh_a.n_faces(); ++f) {
    const auto vs = s.mesh_a.vertices(Face(static_cast<int>(f)));
    for (int k = 0; k < 3; ++k) {
      auto& sp = m.on_a[static_cast<size_t>(vs[static_cast<size_t>(k)].idx())];
      if (sp.face.is_valid()) continue;
      sp.face = Face(static_cast<int>(f));
      sp.bary = Vec3::Zero();
      sp.bary[k] = 1.0;
    }
  }
  m.on_b = m.on_a;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    m.face_a.emplace_back(static_cast<int>(f));
    m.face_b.emplace_back(static_cast<int>(f));
  }
  return s;
}

inline double area_at(const std::vector<Vec3>& pos, const std::vector<std::array<int, 3>>& faces) {
  double a = 0;
  for (const auto& f : faces)
    a += 0.5 * (pos[static_cast<size_t>(f[1])] - pos[static_cast<size_t>(f[0])])
                   .cross(pos[static_cast<size_t>(f[2])] - pos[static_cast<size_t>(f[0])])
                   .norm();
  return a;
}

}  // namespace polymorph::test
