#pragma once
// Small procedural meshes and helpers shared by the tests.

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "polymorph/io/mesh_data.h"
#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::test {

inline std::string shared_data(const std::string& rel) { return std::string(POLYMORPH_SHARED_DATA) + "/" + rel; }

inline io::MeshData tetrahedron_data() {
  io::MeshData d;
  d.positions = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  d.triangles = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
  return d;
}

/// Octahedron with vertices at +-x, +-y, +-z (ids: 0:+x 1:-x 2:+y 3:-y 4:+z 5:-z).
inline io::MeshData octahedron_data() {
  io::MeshData d;
  d.positions = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  d.triangles = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  return d;
}

/// Torus with `nu` segments around the axis (z) and `nv` around the tube.
inline io::MeshData torus_data(int nu, int nv, double R = 1.0, double r = 0.4) {
  io::MeshData d;
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, v = 2 * M_PI * j / nv;
      d.positions.emplace_back((R + r * std::cos(v)) * std::cos(u), (R + r * std::cos(v)) * std::sin(u), r * std::sin(v));
    }
  auto id = [&](int i, int j) { return ((i + nu) % nu) * nv + (j + nv) % nv; };
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < nv; ++j) {
      d.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      d.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return d;
}

/// Unit sphere by `levels` of midpoint subdivision of the octahedron (8 * 4^levels faces).
inline io::MeshData sphere_data(int levels) {
  io::MeshData d = octahedron_data();
  for (int l = 0; l < levels; ++l) {
    std::vector<std::array<int, 3>> tris;
    std::vector<std::pair<std::pair<int, int>, int>> mids;
    auto mid = [&](int a, int b) {
      if (a > b) std::swap(a, b);
      for (auto& m : mids)
        if (m.first == std::make_pair(a, b)) return m.second;
      Vec3 p = (d.positions[static_cast<size_t>(a)] + d.positions[static_cast<size_t>(b)]).normalized();
      d.positions.push_back(p);
      const int id = static_cast<int>(d.positions.size() - 1);
      mids.push_back({{a, b}, id});
      return id;
    };
    for (auto t : d.triangles) {
      int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
      tris.push_back({t[0], ab, ca});
      tris.push_back({ab, t[1], bc});
      tris.push_back({ca, bc, t[2]});
      tris.push_back({ab, bc, ca});
    }
    d.triangles = std::move(tris);
  }
  return d;
}

/// One row of ../shared/data/MANIFEST.tsv (counts after welding for glTF; `faces` counts polygons).
struct ManifestRow {
  std::string file;  ///< relative to the shared data folder, e.g. "genus0/small/spot_dec300.obj"
  size_t verts = 0;
  size_t faces = 0;
  bool closed = false;
  size_t components = 0;
  int genus = 0;
};

/// Every row of MANIFEST.tsv (the header skipped).
inline std::vector<ManifestRow> read_manifest() {
  std::ifstream in(shared_data("MANIFEST.tsv"));
  std::vector<ManifestRow> rows;
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::vector<std::string> col;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, '\t')) col.push_back(c);
    if (col.size() < 8) continue;
    ManifestRow r;
    r.file = col[0];
    r.verts = std::stoul(col[3]);
    r.faces = std::stoul(col[4]);
    r.closed = col[5] == "yes";
    r.components = std::stoul(col[6]);
    r.genus = std::stoi(col[7]);
    rows.push_back(r);
  }
  return rows;
}

inline SurfaceMesh mesh_of(const io::MeshData& d) { return SurfaceMesh::from_triangles(d.positions, d.triangles); }

/// Relative difference |a-b| / max(|a|,|b|,tiny).
inline double rel_diff(double a, double b) {
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), 1e-300});
}

}  // namespace polymorph::test
