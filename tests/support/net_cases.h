#pragma once
// Feature-net test cases shared by decompose_test and the net benchmark: octahedral nets of
// axis-extreme vertices, and dense nets on procedural star-shaped blobs.

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/io/mesh_data.h"
#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::test {

/// The real pairs of the feature-net issue, decomposed by their octahedral nets (octahedral_net).
inline const std::vector<std::pair<std::string, std::string>> kRealOctahedralPairs = {
    {"genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj"},
    {"genus0/small/spot_dec600.obj", "genus0/small/blub_dec600.obj"},
    {"genus0/small/spot_low_resolution.obj", "genus0/small/fish_low_resolution.obj"},
    {"genus0/small/sphere.obj", "genus0/small/fish_low_resolution.obj"},
    {"genus0/medium/bunny.obj", "genus0/medium/penguin.obj"},
};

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

namespace polymorph::test {

/// Angles (u, v) of every vertex of a genus-1 mesh: u around the hole axis through `centre`
/// (right-handed about +axis), v around the tube, measured from the mean radius and height of
/// the vertices in u's 16-sector bin.
inline std::vector<std::pair<double, double>> torus_angles(const SurfaceMesh& m, int axis, const Vec3& centre) {
  const int o0 = (axis + 1) % 3, o1 = (axis + 2) % 3;
  const int bins = 16;
  std::vector<double> R(bins, 0), H(bins, 0), C(bins, 0);
  std::vector<std::array<double, 3>> urh;
  for (const Vec3& p : m.positions()) {
    const Vec3 d = p - centre;
    urh.push_back({std::atan2(d[o1], d[o0]), std::hypot(d[o0], d[o1]), d[axis]});
  }
  auto bin = [&](double u) { return static_cast<size_t>(static_cast<int>((u + M_PI) / (2 * M_PI) * bins) % bins); };
  for (const auto& [u, r, h] : urh) R[bin(u)] += r, H[bin(u)] += h, C[bin(u)] += 1;
  std::vector<std::pair<double, double>> uv;
  for (const auto& [u, r, h] : urh) {
    const size_t b = bin(u);
    uv.emplace_back(u, std::atan2(h - H[b] / std::max(C[b], 1.0), r - R[b] / std::max(C[b], 1.0)));
  }
  return uv;
}

/// The vertex whose angles are nearest to (u, v).
inline int torus_vertex_at(const std::vector<std::pair<double, double>>& uv, double u, double v) {
  int best = 0;
  double bd = 1e300;
  for (size_t k = 0; k < uv.size(); ++k) {
    const double du = std::remainder(uv[k].first - u, 2 * M_PI), dv = std::remainder(uv[k].second - v, 2 * M_PI);
    if (du * du + dv * dv < bd) bd = du * du + dv * dv, best = static_cast<int>(k);
  }
  return best;
}

/// A genus-1 mesh with the axis of its hole, for corresponding features by angle.
struct TorusFrame {
  int axis = 2;
  Vec3 centre = Vec3::Zero();
};

/// `n` random corresponding feature pairs (seeded, deterministic) on two genus-1 meshes: angles
/// (u, v) drawn uniformly, at least `min_sep` apart on the unit-radius torus (R = 1, r = 0.4),
/// each snapped to the vertex nearest in angle on both meshes (pairs that would reuse a vertex
/// are drawn again). Returns the feature file (features by vertex id, no chains).
inline nlohmann::json random_torus_features(const SurfaceMesh& a, const TorusFrame& fa, const SurfaceMesh& b,
                                            const TorusFrame& fb, int n, unsigned seed, double min_sep = 0.35) {
  const auto uva = torus_angles(a, fa.axis, fa.centre), uvb = torus_angles(b, fb.axis, fb.centre);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ang(-M_PI, M_PI);
  std::vector<std::pair<double, double>> picked;
  std::vector<int> va, vb;
  nlohmann::json j;
  j["features"] = nlohmann::json::array();
  for (int tries = 0; static_cast<int>(picked.size()) < n && tries < 100000; ++tries) {
    const double u = ang(rng), v = ang(rng);
    bool close = false;
    for (const auto& [pu, pv] : picked) {
      const double du = std::remainder(u - pu, 2 * M_PI) * (1 + 0.4 * std::cos(0.5 * (v + pv))),
                   dv = 0.4 * std::remainder(v - pv, 2 * M_PI);
      close = close || du * du + dv * dv < min_sep * min_sep;
    }
    if (close) continue;
    const int ia = torus_vertex_at(uva, u, v), ib = torus_vertex_at(uvb, u, v);
    if (std::find(va.begin(), va.end(), ia) != va.end() || std::find(vb.begin(), vb.end(), ib) != vb.end()) continue;
    picked.emplace_back(u, v);
    va.push_back(ia);
    vb.push_back(ib);
    j["features"].push_back({{"a", ia}, {"b", ib}});
  }
  return j;
}

}  // namespace polymorph::test
