// Trajectory edits on a ~100k-vertex merged mesh (bar: < 50 ms per edit).
// The mesh is a cube-sphere (6 patches, 8 features on the cube corners, 12 chains on its edges)
// morphing to a twisted, squashed copy, so every weight kind (feature, chain, interior) occurs.

#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <unordered_map>

#include "polymorph/morph/trajectory.h"

namespace {

using polymorph::MergedMesh;
using polymorph::Vec3;

MergedMesh cube_sphere(int n) {
  MergedMesh m;
  std::unordered_map<long long, int> id;
  auto key = [&](int i, int j, int k) { return (static_cast<long long>(i) * (n + 1) + j) * (n + 1) + k; };
  auto extreme = [&](int c) { return c == 0 || c == n; };
  std::array<int, 8> corner_feature{};
  int n_features = 0;
  for (auto& c : corner_feature) c = n_features++;
  auto vertex = [&](int i, int j, int k) {
    auto [it, fresh] = id.try_emplace(key(i, j, k), static_cast<int>(m.pos_a.size()));
    if (!fresh) return it->second;
    const Vec3 c(2.0 * i / n - 1.0, 2.0 * j / n - 1.0, 2.0 * k / n - 1.0);
    const Vec3 p = c.normalized();
    m.pos_a.push_back(p);
    const double ang = 0.8 * p.z();
    const Vec3 q(1.5 * p.x(), 0.7 * p.y(), p.z());
    m.pos_b.push_back(Vec3(std::cos(ang) * q.x() - std::sin(ang) * q.y(), std::sin(ang) * q.x() + std::cos(ang) * q.y(), q.z()));
    const int ext = extreme(i) + extreme(j) + extreme(k);
    int feature = -1, chain = -1, patch = -1;
    double t = 0;
    if (ext == 3) {
      feature = (i == n) + 2 * (j == n) + 4 * (k == n);
    } else if (ext == 2) {
      // chain along the free axis; its id from the axis and the two fixed coordinates
      const int axis = !extreme(i) ? 0 : !extreme(j) ? 1 : 2;
      const int a = axis == 0 ? j : i, b = axis == 2 ? j : k;
      chain = 4 * axis + (a == n) + 2 * (b == n);
      t = (axis == 0 ? i : axis == 1 ? j : k) / static_cast<double>(n);
    } else {
      const int axis = extreme(i) ? 0 : extreme(j) ? 1 : 2;
      const int c2 = axis == 0 ? i : axis == 1 ? j : k;
      patch = 2 * axis + (c2 == n);
    }
    m.feature.push_back(feature);
    m.chain.push_back(chain);
    m.chain_t.push_back(t);
    m.patch.push_back(patch);
    return it->second;
  };
  // Six faces of the cube as grids; orientation outward.
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int patch = 2 * axis + side;
      for (int u = 0; u < n; ++u)
        for (int v = 0; v < n; ++v) {
          auto at = [&](int uu, int vv) {
            int c[3];
            c[axis] = side ? n : 0;
            c[(axis + 1) % 3] = uu;
            c[(axis + 2) % 3] = vv;
            return vertex(c[0], c[1], c[2]);
          };
          const int a = at(u, v), b = at(u + 1, v), c = at(u + 1, v + 1), d = at(u, v + 1);
          if (side) {
            m.faces.push_back({a, b, c});
            m.faces.push_back({a, c, d});
          } else {
            m.faces.push_back({a, c, b});
            m.faces.push_back({a, d, c});
          }
          m.face_patch.push_back(patch);
          m.face_patch.push_back(patch);
        }
    }
  return m;
}

const MergedMesh& mesh_100k() {
  static const MergedMesh m = cube_sphere(129);  // 6 * 129^2 + 2 = 99,848 vertices
  return m;
}

void BM_TrajectoryWeights100k(benchmark::State& state) {
  const auto& m = mesh_100k();
  for (auto _ : state) benchmark::DoNotOptimize(polymorph::morph::compute_trajectory_weights(m));
  state.counters["vertices"] = static_cast<double>(m.n_vertices());
}
BENCHMARK(BM_TrajectoryWeights100k)->Unit(benchmark::kMillisecond);

void BM_TrajectoryEdit100k(benchmark::State& state) {
  const auto& m = mesh_100k();
  const auto w = polymorph::morph::compute_trajectory_weights(m);
  polymorph::morph::TrajectorySettings s;
  s.easing = polymorph::morph::Easing::parse("ease-in-out");
  for (int f = 0; f < 8; ++f) s.features.push_back({.feature = f, .tangent_a = Vec3(0, 0, 1), .tangent_b = Vec3(1, 0, 0), .start = 0.0, .end = 1.0});
  int i = 0;
  for (auto _ : state) {
    s.features[static_cast<size_t>(i % 8)].tangent_a = Vec3(0.1 * i, 1, 0);  // one tangent drag
    ++i;
    benchmark::DoNotOptimize(polymorph::morph::compute_trajectories(m, w, s));
  }
  state.counters["vertices"] = static_cast<double>(m.n_vertices());
}
BENCHMARK(BM_TrajectoryEdit100k)->Unit(benchmark::kMillisecond);

}  // namespace
