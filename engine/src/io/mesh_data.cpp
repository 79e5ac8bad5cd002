#include "polymorph/io/mesh_data.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <unordered_map>

#include <nlohmann/json.hpp>

namespace polymorph::io {


WeldResult weld(const MeshData& in, const WeldOptions& opt) {
  WeldResult r;
  const size_t n = in.positions.size();
  std::vector<int> used(n, 0);
  for (const auto& t : in.triangles)
    for (int v : t)
      if (v >= 0 && static_cast<size_t>(v) < n) used[static_cast<size_t>(v)] = 1;
  std::vector<int> rep(n, -1);  // representative (new id) of each old vertex
  std::vector<Vec3> out_pos;
  if (!opt.weld) {
    for (size_t i = 0; i < n; ++i)
      if (used[i]) {
        rep[i] = static_cast<int>(out_pos.size());
        out_pos.push_back(in.positions[i]);
      }
  } else if (opt.tolerance <= 0) {
    // Exact duplicates (+0 and -0 alike): sort the used vertices by position, then ties by
    // index, so each run of equal positions starts with its first vertex, which represents it.
    // A vertex with a NaN coordinate equals nothing (not even itself) and stays alone.
    auto coord = [&](size_t i, int c) {
      const double x = in.positions[i][c];
      return x == 0.0 ? 0.0 : x;
    };
    std::vector<std::uint32_t> order;
    order.reserve(n);
    for (size_t i = 0; i < n; ++i)
      if (used[i] && !in.positions[i].hasNaN()) order.push_back(static_cast<std::uint32_t>(i));
    auto less = [&](std::uint32_t i, std::uint32_t j) {
      for (int c = 0; c < 3; ++c) {
        const double x = coord(i, c), y = coord(j, c);
        if (x != y) return x < y;
      }
      return i < j;
    };
    std::sort(order.begin(), order.end(), less);
    std::vector<std::uint32_t> leader(n);
    for (size_t i = 0; i < n; ++i) leader[i] = static_cast<std::uint32_t>(i);
    for (size_t r = 1; r < order.size(); ++r) {
      const std::uint32_t i = order[r - 1], j = order[r];
      if (coord(i, 0) == coord(j, 0) && coord(i, 1) == coord(j, 1) && coord(i, 2) == coord(j, 2)) leader[j] = leader[i];
    }
    for (size_t i = 0; i < n; ++i) {
      if (!used[i]) continue;
      if (leader[i] == i) {
        rep[i] = static_cast<int>(out_pos.size());
        out_pos.push_back(in.positions[i]);
      } else {
        rep[i] = rep[leader[i]];
        ++r.merged;
      }
    }
  } else {
    // Grid hashing with cell = tolerance; a vertex joins the first earlier representative within
    // tolerance in its 27 neighbouring cells.
    const double cell = opt.tolerance;
    auto cell_of = [&](const Vec3& p) {
      return std::array<long long, 3>{static_cast<long long>(std::floor(p.x() / cell)),
                                      static_cast<long long>(std::floor(p.y() / cell)),
                                      static_cast<long long>(std::floor(p.z() / cell))};
    };
    struct CellHash {
      size_t operator()(const std::array<long long, 3>& c) const {
        return static_cast<size_t>(c[0] * 73856093LL ^ c[1] * 19349663LL ^ c[2] * 83492791LL);
      }
    };
    std::unordered_map<std::array<long long, 3>, std::vector<int>, CellHash> grid;
    for (size_t i = 0; i < n; ++i) {
      if (!used[i]) continue;
      const Vec3& p = in.positions[i];
      if (!p.allFinite() || (p / cell).cwiseAbs().maxCoeff() > 1e15) {
        // NaN/Inf (reported by validation) or beyond the grid: a vertex of its own.
        rep[i] = static_cast<int>(out_pos.size());
        out_pos.push_back(p);
        continue;
      }
      auto c = cell_of(p);
      int found = -1;
      for (long long dx = -1; dx <= 1 && found < 0; ++dx)
        for (long long dy = -1; dy <= 1 && found < 0; ++dy)
          for (long long dz = -1; dz <= 1 && found < 0; ++dz) {
            auto it = grid.find({c[0] + dx, c[1] + dy, c[2] + dz});
            if (it == grid.end()) continue;
            for (int id : it->second)
              if ((out_pos[static_cast<size_t>(id)] - p).norm() <= opt.tolerance) {
                found = id;
                break;
              }
          }
      if (found >= 0) {
        rep[i] = found;
        ++r.merged;
      } else {
        rep[i] = static_cast<int>(out_pos.size());
        grid[c].push_back(rep[i]);
        out_pos.push_back(p);
      }
    }
  }
  r.unreferenced = static_cast<size_t>(std::count(used.begin(), used.end(), 0));
  r.data.positions = std::move(out_pos);
  r.data.triangles.reserve(in.triangles.size());
  for (size_t f = 0; f < in.triangles.size(); ++f) {
    std::array<int, 3> t{};
    for (int k = 0; k < 3; ++k) {
      const int v = in.triangles[f][static_cast<size_t>(k)];
      if (v < 0 || static_cast<size_t>(v) >= n)
        throw Error(ErrorCode::kIndexOutOfRange,
                    "face " + std::to_string(f) + " refers to vertex " + std::to_string(v) +
                        " but there are " + std::to_string(n) + " vertices",
                    {{"face", f}, {"vertex", v}});
      t[static_cast<size_t>(k)] = rep[static_cast<size_t>(v)];
    }
    r.data.triangles.push_back(t);
  }
  r.data.corner_normals = in.corner_normals;
  r.data.corner_uvs = in.corner_uvs;
  r.data.corner_colors = in.corner_colors;
  r.data.texture_name = in.texture_name;
  r.data.source_faces = in.source_faces;
  return r;
}

SurfaceMesh to_surface_mesh(const MeshData& data) {
  SurfaceMesh m = SurfaceMesh::from_triangles(data.positions, data.triangles);
  // Face f was built from triangle f with halfedges (t0->t1, t1->t2, t2->t0): halfedge(f) is
  // the first of them, pointing to t1. Corner k (vertex t_k) is the halfedge pointing to t_k.
  auto corner_halfedge = [&](size_t f, int k) {
    Halfedge h = m.halfedge(Face(static_cast<int>(f)));  // -> t1
    if (k == 1) return h;
    if (k == 2) return m.next(h);
    return m.next(m.next(h));
  };
  const size_t nf = data.triangles.size();
  if (data.corner_normals.size() == nf * 3) {
    m.enable_corner_normals();
    for (size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k)
        m.corner_normals()[static_cast<size_t>(corner_halfedge(f, k).idx())] = data.corner_normals[3 * f + static_cast<size_t>(k)];
  }
  if (data.corner_uvs.size() == nf * 3) {
    m.enable_corner_uvs();
    for (size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k)
        m.corner_uvs()[static_cast<size_t>(corner_halfedge(f, k).idx())] = data.corner_uvs[3 * f + static_cast<size_t>(k)];
  }
  if (data.corner_colors.size() == nf * 3) {
    m.enable_corner_colors();
    for (size_t f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k)
        m.corner_colors()[static_cast<size_t>(corner_halfedge(f, k).idx())] = data.corner_colors[3 * f + static_cast<size_t>(k)];
  }
  return m;
}

}  // namespace polymorph::io
