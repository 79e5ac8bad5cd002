#pragma once
// Feature-net test cases shared by decompose_test and the net benchmark: octahedral nets of
// axis-extreme vertices, and dense nets on procedural star-shaped blobs.

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/io/mesh_data.h"
#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::test {

/// Octahedral net: features = the vertex farthest along +-x, +-y, +-z from the bounding-box
/// centre of each mesh, given as 3D points; chains = the 12 octahedron edges.
inline nlohmann::json octahedral_net(const SurfaceMesh& a, const SurfaceMesh& b) {
  auto extremes = [](const SurfaceMesh& m) {
    Vec3 lo = m.positions()[0], hi = lo;
    for (const Vec3& p : m.positions()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
    const Vec3 c = 0.5 * (lo + hi);
    std::vector<Vec3> out;
    for (int k = 0; k < 3; ++k)
      for (double s : {1.0, -1.0}) {
        Vec3 best = m.positions()[0];
        for (const Vec3& p : m.positions())
          if (s * (p[k] - c[k]) > s * (best[k] - c[k])) best = p;
        out.push_back(best);
      }
    return out;
  };
  const auto ea = extremes(a), eb = extremes(b);
  nlohmann::json j;
  for (size_t i = 0; i < 6; ++i)
    j["features"].push_back({{"a", {ea[i].x(), ea[i].y(), ea[i].z()}}, {"b", {eb[i].x(), eb[i].y(), eb[i].z()}}});
  j["chains"] = nlohmann::json::parse("[[0,2],[0,3],[0,4],[0,5],[1,2],[1,3],[1,4],[1,5],[2,4],[2,5],[3,4],[3,5]]");
  return j;
}

/// A sphere triangulated as a frequency-n geodesic octahedron (8 n^2 faces) with every vertex
/// jittered randomly along the sphere, then displaced by a smooth radial field (star-shaped).
inline io::MeshData blob_data(int n, unsigned seed) {
  const Vec3 c[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const int faces[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  io::MeshData d;
  std::map<std::tuple<long, long, long>, int> ids;
  auto vid = [&](const Vec3& p) {
    const auto key = std::make_tuple(std::lround(p.x() * 1e7), std::lround(p.y() * 1e7), std::lround(p.z() * 1e7));
    auto it = ids.find(key);
    if (it != ids.end()) return it->second;
    d.positions.push_back(p);
    return ids[key] = static_cast<int>(d.positions.size() - 1);
  };
  for (const auto& f : faces) {
    auto P = [&](int i, int j) { return vid((c[f[0]] * (n - i - j) + c[f[1]] * i + c[f[2]] * j) / n); };
    for (int i = 0; i < n; ++i)
      for (int j = 0; i + j < n; ++j) {
        d.triangles.push_back({P(i, j), P(i + 1, j), P(i, j + 1)});
        if (i + j + 2 <= n) d.triangles.push_back({P(i + 1, j), P(i + 1, j + 1), P(i, j + 1)});
      }
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double h = 1.5 / n;  // about a third of an edge
  for (Vec3& p : d.positions) {
    p.normalize();
    p = (p + 0.3 * h * Vec3(u(rng), u(rng), u(rng))).normalized();
    const double r = 1.0 + 0.25 * std::sin(3 * p.x() + 1) * std::cos(2 * p.y()) + 0.15 * std::sin(4 * p.z() + 2 * p.x());
    p *= r;
  }
  return d;
}

/// `count` well-spread unit directions (Fibonacci sphere).
inline std::vector<Vec3> spread_directions(int count) {
  std::vector<Vec3> out;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / count, r = std::sqrt(1 - z * z);
    out.emplace_back(r * std::cos(golden * i), r * std::sin(golden * i), z);
  }
  return out;
}

/// Edges of the convex hull of points on the unit sphere (brute force; fine for ~100 points).
inline std::vector<std::pair<int, int>> hull_edges(const std::vector<Vec3>& p) {
  const int n = static_cast<int>(p.size());
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      for (int k = j + 1; k < n; ++k) {
        const Vec3 nrm = (p[j] - p[i]).cross(p[k] - p[i]);
        int pos = 0, neg = 0;
        for (int l = 0; l < n; ++l) {
          if (l == i || l == j || l == k) continue;
          const double s = nrm.dot(p[l] - p[i]);
          (s > 0 ? pos : neg)++;
        }
        if (pos && neg) continue;
        for (auto e : {std::make_pair(i, j), std::make_pair(j, k), std::make_pair(i, k)})
          if (std::find(edges.begin(), edges.end(), e) == edges.end()) edges.push_back(e);
      }
  return edges;
}

/// Dense net on two star-shaped meshes: the feature on each mesh is the vertex closest to each
/// direction's ray; the chains are the edges of the convex hull of the directions.
inline nlohmann::json dense_net(const SurfaceMesh& a, const SurfaceMesh& b, int count) {
  const auto dirs = spread_directions(count);
  auto closest = [](const SurfaceMesh& m, const Vec3& d) {
    int best = 0;
    double bd = -2;
    for (size_t i = 0; i < m.n_vertices(); ++i) {
      const double s = m.positions()[i].normalized().dot(d);
      if (s > bd) bd = s, best = static_cast<int>(i);
    }
    return best;
  };
  nlohmann::json j;
  for (const Vec3& d : dirs) j["features"].push_back({{"a", closest(a, d)}, {"b", closest(b, d)}});
  for (auto [x, y] : hull_edges(dirs)) j["chains"].push_back({x, y});
  return j;
}

}  // namespace polymorph::test
