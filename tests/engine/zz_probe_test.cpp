#include <gtest/gtest.h>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/io/load.h"
#include "polymorph/pipeline/pipeline.h"
using namespace polymorph;
using namespace polymorph::test;
namespace {
void svg_side(std::ofstream& o, const MappedPatchSide& s, const char* col, double w) {
  for (const auto& t : s.triangles)
    for (int k = 0; k < 3; ++k) {
      const Vec2 p = s.uv[size_t(t[k])], q = s.uv[size_t(t[(k + 1) % 3])];
      o << "<line x1='" << p.x() << "' y1='" << -p.y() << "' x2='" << q.x() << "' y2='" << -q.y() << "' stroke='" << col << "' stroke-width='" << w << "'/>\n";
    }
}
}
TEST(ZZProbe, Svg) {
  const char* pa = std::getenv("PA"); const char* pb = std::getenv("PB");
  if (!pa) GTEST_SKIP();
  const auto a = io::load_mesh_file(shared_data(pa)).mesh, b = io::load_mesh_file(shared_data(pb)).mesh;
  pipeline::PipelineOptions opt;
  if (std::getenv("NOALIGN")) opt.align.method = AlignMethod::kNone;
  const auto r = pipeline::run(a, b, parse_features(octahedral_net(a, b)), opt);
  for (const auto& m : r.maps) {
    std::ofstream o("/tmp/svg/p" + std::to_string(m.patch) + ".svg");
    o << "<svg xmlns='http://www.w3.org/2000/svg' viewBox='-1.05 -1.05 2.1 2.1' width='1000' height='1000'><rect x='-2' y='-2' width='4' height='4' fill='white'/>\n";
    svg_side(o, m.a, "red", 0.0015);
    svg_side(o, m.b, "blue", 0.0015);
    o << "</svg>\n";
  }
  std::cout << r.stats["merged"].dump() << "\n";
  const auto& d = r.decomposition;
  for (size_t pi = 0; pi < r.maps.size(); ++pi) {
    const auto& m = r.maps[pi];
    const auto& ps = r.stats["per_patch"][pi];
    auto info = [&](const MappedPatchSide& s, const SurfaceMesh& mesh) {
      std::vector<int> side_of(s.uv.size(), -2);
      for (size_t k = 0; k < s.boundary.size(); ++k) side_of[size_t(s.boundary[k])] = s.boundary_side[k];
      int c = 0;
      for (const auto& t : s.triangles) {
        int nbv = 0;
        for (int k = 0; k < 3; ++k) nbv += side_of[size_t(t[k])] >= -1;
        c += nbv == 3;
      }
      double area = 0; for (Face f : s.faces) area += mesh.face_area(f);
      std::cout << " int " << s.uv.size() - s.boundary.size() << " bnd " << s.boundary.size() << " allbnd " << c << " area " << area;
    };
    auto edges = [&](const MappedPatchSide& s) {
      std::vector<char> bd(s.uv.size(), 0);
      for (int v : s.boundary) bd[size_t(v)] = 1;
      std::vector<std::array<int, 3>> es;  // u, v, touches border
      for (const auto& t : s.triangles)
        for (int k = 0; k < 3; ++k) {
          int u = t[k], v = t[(k + 1) % 3];
          if (u > v) std::swap(u, v);
          if (bd[size_t(u)] && bd[size_t(v)]) { // skip polygon sides: consecutive border
            bool side = false; const size_t nb = s.boundary.size();
            for (size_t q = 0; q < nb; ++q) { int x = s.boundary[q], y = s.boundary[(q + 1) % nb]; if ((x == u && y == v) || (x == v && y == u)) side = true; }
            if (side) continue;
          }
          es.push_back({u, v, bd[size_t(u)] + bd[size_t(v)]});
        }
      std::sort(es.begin(), es.end()); es.erase(std::unique(es.begin(), es.end()), es.end());
      return es;
    };
    const auto ea = edges(m.a), eb = edges(m.b);
    long cls[3][3] = {};
    auto orient = [](const Vec2& a, const Vec2& b, const Vec2& c) { double d = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x(); return d > 1e-14 ? 1 : d < -1e-14 ? -1 : 0; };
    for (const auto& x : ea) for (const auto& y : eb) {
      const Vec2 &p1 = m.a.uv[size_t(x[0])], &p2 = m.a.uv[size_t(x[1])], &q1 = m.b.uv[size_t(y[0])], &q2 = m.b.uv[size_t(y[1])];
      if (std::max(p1.x(), p2.x()) < std::min(q1.x(), q2.x()) || std::max(q1.x(), q2.x()) < std::min(p1.x(), p2.x())) continue;
      if (std::max(p1.y(), p2.y()) < std::min(q1.y(), q2.y()) || std::max(q1.y(), q2.y()) < std::min(p1.y(), p2.y())) continue;
      const int o1 = orient(p1, p2, q1), o2 = orient(p1, p2, q2), o3 = orient(q1, q2, p1), o4 = orient(q1, q2, p2);
      if (o1 * o2 < 0 && o3 * o4 < 0) cls[x[2]][y[2]]++;
    }
    std::cout << "  classes (A border ends x B border ends):";
    for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j) std::cout << " " << i << j << "=" << cls[i][j];
    std::cout << "\n";
    std::cout << "patch " << m.patch << " X " << ps["crossings"] << " A:"; info(m.a, d.mesh_a); std::cout << " B:"; info(m.b, d.mesh_b); std::cout << "\n";
  }
}
TEST(ZZProbe, Paper86) {
  if (!std::getenv("P86")) GTEST_SKIP();
  const auto a = mesh_of(blob_data(25, 1)), b = mesh_of(blob_data(46, 2));
  const auto spec = parse_features(dense_net(a, b, 45));
  for (int i = 0; i < 3; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = pipeline::run(a, b, spec);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "paper86 total " << ms << " ms, decompose " << r.stats["timings_ms"]["decompose"] << " patches " << r.stats["patches"] << " ratio " << r.stats["size_ratio"] << " ad " << r.stats["area_distortion"] << "\n";
  }
}
