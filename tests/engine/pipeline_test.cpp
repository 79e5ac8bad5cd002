// The stages after decomposition on procedural pairs with hand-made nets: octants of
// octahedron / cube / sphere, a 2 x 2 grid net on two tori of different resolution, and
// self-merges. Every merged mesh must satisfy all invariants.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <sys/wait.h>
#include <cmath>
#include <map>
#include <set>

#include "fixtures.h"
#include "merged_checks.h"
#include "net_cases.h"
#include "polymorph/io/gltf.h"
#include "polymorph/io/load.h"
#include "polymorph/overlay/predicates.h"
#include "polymorph/pipeline/pipeline.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {

const Vec3 kAxes[6] = {Vec3(1, 0, 0), Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(0, 0, 1), Vec3(0, 0, -1)};

Vertex extreme_vertex(const SurfaceMesh& m, const Vec3& dir) {
  // Farthest along dir, ties broken toward the axis (the cube has whole faces at x = 1).
  auto score = [&](Vertex v) {
    const Vec3& p = m.position(v);
    return p.dot(dir) - 1e-3 * (p - p.dot(dir) * dir).norm();
  };
  Vertex best(0);
  for (size_t v = 0; v < m.n_vertices(); ++v)
    if (score(Vertex(static_cast<int>(v))) > score(best)) best = Vertex(static_cast<int>(v));
  return best;
}

// The arc of vertices from axis point i to axis point j in their coordinate plane (the third
// coordinate exactly 0), ordered by angle.
std::vector<Vertex> arc(const SurfaceMesh& m, int i, int j) {
  const Vec3 di = kAxes[i], dj = kAxes[j];
  const Vec3 n = di.cross(dj);
  std::vector<std::pair<double, Vertex>> pts;
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    const Vec3& p = m.position(Vertex(static_cast<int>(v)));
    if (std::abs(p.dot(n)) > 1e-12 || p.dot(di) < -1e-12 || p.dot(dj) < -1e-12 || p.norm() < 1e-9) continue;
    pts.emplace_back(std::atan2(p.dot(dj), p.dot(di)), Vertex(static_cast<int>(v)));
  }
  std::sort(pts.begin(), pts.end());
  std::vector<Vertex> out;
  for (const auto& pv : pts) out.push_back(pv.second);
  return out;
}

// Net of the 12 octant arcs: 6 features on the axes, 8 triangular patches.
Decomposition octant_decomposition(const SurfaceMesh& a, const SurfaceMesh& b) {
  Decomposition d;
  d.mesh_a = a;
  d.mesh_b = b;
  for (const Vec3& ax : kAxes) {
    d.feature_a.push_back(extreme_vertex(a, ax));
    d.feature_b.push_back(extreme_vertex(b, ax));
  }
  std::map<std::pair<int, int>, int> chain_of;
  for (int i = 0; i < 6; ++i)
    for (int j = i + 1; j < 6; ++j) {
      if (j == (i ^ 1)) continue;  // opposite axes
      Chain c;
      c.from = i;
      c.to = j;
      c.path_a = arc(a, i, j);
      c.path_b = arc(b, i, j);
      chain_of[{i, j}] = static_cast<int>(d.chains.size());
      d.chains.push_back(c);
    }
  // Octant (sx, sy, sz): corners +-x, +-y, +-z; counter-clockwise from outside when the sign
  // product is positive in the order x, y, z.
  d.face_patch_a.assign(a.n_faces(), -1);
  d.face_patch_b.assign(b.n_faces(), -1);
  for (int o = 0; o < 8; ++o) {
    const int sx = o & 1 ? -1 : 1, sy = o & 2 ? -1 : 1, sz = o & 4 ? -1 : 1;
    std::array<int, 3> corner = {sx > 0 ? 0 : 1, sy > 0 ? 2 : 3, sz > 0 ? 4 : 5};
    if (sx * sy * sz < 0) std::swap(corner[1], corner[2]);
    Patch p;
    for (int k = 0; k < 3; ++k) {
      const int u = corner[static_cast<size_t>(k)], w = corner[static_cast<size_t>((k + 1) % 3)];
      const bool rev = u > w;
      p.sides.push_back({chain_of.at({std::min(u, w), std::max(u, w)}), rev});
    }
    auto assign = [&](const SurfaceMesh& m, std::vector<Face>& faces, std::vector<int>& fp) {
      for (size_t f = 0; f < m.n_faces(); ++f) {
        Vec3 c = Vec3::Zero();
        for (Vertex v : m.vertices(Face(static_cast<int>(f)))) c += m.position(v);
        if (c.x() * sx > 0 && c.y() * sy > 0 && c.z() * sz > 0) {
          faces.emplace_back(static_cast<int>(f));
          fp[f] = o;
        }
      }
    };
    assign(a, p.faces_a, d.face_patch_a);
    assign(b, p.faces_b, d.face_patch_b);
    d.patches.push_back(p);
  }
  d.genus = 0;
  return d;
}

// Torus (torus_data layout: vertex (i, j) = i * nv + j) cut by the grid lines i in {0, nu/2}
// and j in {0, nv/2}: 4 features, 8 chains, 4 quadrilateral patches.
Decomposition torus_grid_decomposition(int nu_a, int nv_a, int nu_b, int nv_b) {
  Decomposition d;
  d.mesh_a = mesh_of(torus_data(nu_a, nv_a));
  d.mesh_b = mesh_of(torus_data(nu_b, nv_b));
  auto id = [](int nu, int nv, int i, int j) { return Vertex(((i % nu + nu) % nu) * nv + (j % nv + nv) % nv); };
  for (int fi = 0; fi < 2; ++fi)
    for (int fj = 0; fj < 2; ++fj) {
      d.feature_a.push_back(id(nu_a, nv_a, fi * nu_a / 2, fj * nv_a / 2));
      d.feature_b.push_back(id(nu_b, nv_b, fi * nu_b / 2, fj * nv_b / 2));
    }
  auto feature = [](int fi, int fj) { return (fi % 2) * 2 + (fj % 2); };
  // u-chains: along i at fixed j = fj, from fi to fi + 1; v-chains: along j at fixed i.
  std::map<std::array<int, 3>, int> chain_of;  // (kind, fi, fj)
  for (int kind = 0; kind < 2; ++kind)
    for (int fi = 0; fi < 2; ++fi)
      for (int fj = 0; fj < 2; ++fj) {
        Chain c;
        auto path = [&](int nu, int nv) {
          std::vector<Vertex> p;
          if (kind == 0)
            for (int i = fi * nu / 2; i <= (fi + 1) * nu / 2; ++i) p.push_back(id(nu, nv, i, fj * nv / 2));
          else
            for (int j = fj * nv / 2; j <= (fj + 1) * nv / 2; ++j) p.push_back(id(nu, nv, fi * nu / 2, j));
          return p;
        };
        c.from = feature(fi, fj);
        c.to = kind == 0 ? feature(fi + 1, fj) : feature(fi, fj + 1);
        c.path_a = path(nu_a, nv_a);
        c.path_b = path(nu_b, nv_b);
        chain_of[{kind, fi, fj}] = static_cast<int>(d.chains.size());
        d.chains.push_back(c);
      }
  d.face_patch_a.assign(d.mesh_a.n_faces(), -1);
  d.face_patch_b.assign(d.mesh_b.n_faces(), -1);
  for (int qi = 0; qi < 2; ++qi)
    for (int qj = 0; qj < 2; ++qj) {
      Patch p;
      p.sides = {{chain_of.at({0, qi, qj}), false},
                 {chain_of.at({1, (qi + 1) % 2, qj}), false},
                 {chain_of.at({0, qi, (qj + 1) % 2}), true},
                 {chain_of.at({1, qi, qj}), true}};
      const int pid = static_cast<int>(d.patches.size());
      auto assign = [&](int nu, int nv, std::vector<Face>& faces, std::vector<int>& fp) {
        // torus_data: cell (i, j) holds faces 2 (i nv + j) and 2 (i nv + j) + 1.
        for (int i = qi * nu / 2; i < (qi + 1) * nu / 2; ++i)
          for (int j = qj * nv / 2; j < (qj + 1) * nv / 2; ++j)
            for (int k = 0; k < 2; ++k) {
              const int f = 2 * (i * nv + j) + k;
              faces.emplace_back(f);
              fp[static_cast<size_t>(f)] = pid;
            }
      };
      assign(nu_a, nv_a, p.faces_a, d.face_patch_a);
      assign(nu_b, nv_b, p.faces_b, d.face_patch_b);
      d.patches.push_back(p);
    }
  d.genus = 1;
  return d;
}

void expect_invariants(const pipeline::MorphResult& r) {
  expect_merged_invariants(r);
  // Every merged vertex's points on A and B are where its barycentric coordinates say.
  const MergedMesh& m = r.merged;
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    const auto fa = r.decomposition.mesh_a.vertices(m.on_a[v].face);
    Vec3 pa = Vec3::Zero();
    for (int k = 0; k < 3; ++k) pa += m.on_a[v].bary[k] * r.decomposition.mesh_a.position(fa[static_cast<size_t>(k)]);
    ASSERT_LT((pa - m.pos_a[v]).norm(), 1e-12);
    if (m.vertex_a[v] >= 0) {
      ASSERT_LT((m.pos_a[v] - r.decomposition.mesh_a.position(Vertex(m.vertex_a[v]))).norm(), 1e-12);
    }
    if (m.vertex_b[v] >= 0) {
      ASSERT_LT((m.pos_b[v] - r.decomposition.mesh_b.position(Vertex(m.vertex_b[v]))).norm(), 1e-12);
    }
  }
  for (size_t f = 0; f < m.n_faces(); ++f) ASSERT_GE(m.face_patch[f], 0);
  // Every merged face lies in the input faces it names: its corners' points on A (on B) have
  // non-negative barycentric coordinates in face_a (face_b) and are reproduced by them.
  ASSERT_EQ(m.face_a.size(), m.n_faces());
  ASSERT_EQ(m.face_b.size(), m.n_faces());
  auto inside = [](const SurfaceMesh& mesh, Face face, const Vec3& p) {
    const auto vs = mesh.vertices(face);
    const Vec3 a = mesh.position(vs[0]), b = mesh.position(vs[1]), c = mesh.position(vs[2]);
    const Vec3 n = (b - a).cross(c - a);
    const double n2 = n.squaredNorm();
    const Vec3 w((c - b).cross(p - b).dot(n) / n2, (a - c).cross(p - c).dot(n) / n2, (b - a).cross(p - a).dot(n) / n2);
    const double scale = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    return w.minCoeff() > -1e-6 && (w[0] * a + w[1] * b + w[2] * c - p).norm() < 1e-9 * std::max(1.0, scale);
  };
  for (size_t f = 0; f < m.n_faces(); ++f)
    for (int v : m.faces[f]) {
      ASSERT_TRUE(inside(r.decomposition.mesh_a, m.face_a[f], m.pos_a[static_cast<size_t>(v)])) << "face " << f << " vertex " << v;
      ASSERT_TRUE(inside(r.decomposition.mesh_b, m.face_b[f], m.pos_b[static_cast<size_t>(v)])) << "face " << f << " vertex " << v;
    }
}

pipeline::MorphResult run(Decomposition d, MappingMethod method = MappingMethod::kArea, int threads = 2) {
  pipeline::PipelineOptions opt;
  opt.mapping.method = method;
  opt.threads = threads;
  return pipeline::run_decomposed(std::move(d), opt);
}

}  // namespace

TEST(Pipeline, OctahedronToSphere) {
  const auto r = run(octant_decomposition(mesh_of(octahedron_data()), mesh_of(sphere_data(2))));
  expect_invariants(r);
  EXPECT_EQ(r.stats["patches"].get<int>(), 8);
  EXPECT_EQ(r.stats["merged"]["faces"].get<int>(), 128);  // the octahedron's patches are single triangles
}

TEST(Pipeline, CubeToSphereEveryPositiveMapping) {
  const SurfaceMesh cube = io::load_mesh_file(shared_data("genus0/small/cube.obj")).mesh;
  for (MappingMethod m : {MappingMethod::kArea, MappingMethod::kMeanValue, MappingMethod::kUniform}) {
    SCOPED_TRACE(std::string(mapping_method_name(m)));
    const auto r = run(octant_decomposition(cube, mesh_of(sphere_data(3))), m);
    if (getenv("DIAG")) {
      for (size_t f = 0; f < r.merged.n_faces(); ++f) {
        const auto& t = r.merged.face_uv[f];
        const double ar = overlay::orient2d_value(t[0], t[1], t[2]);
        if (overlay::orient2d(t[0], t[1], t[2]) > 0) continue;
        std::string o;
        for (int k = 0; k < 3; ++k) o += std::to_string(static_cast<int>(r.merged.origin[static_cast<size_t>(r.merged.faces[f][static_cast<size_t>(k)])])) + " ";
        fprintf(stderr, "face %zu patch %d area %g origins %s uv (%.17g %.17g) (%.17g %.17g) (%.17g %.17g)\n", f, r.merged.face_patch[f], ar, o.c_str(),
                t[0].x(), t[0].y(), t[1].x(), t[1].y(), t[2].x(), t[2].y());
      }
    }
    expect_invariants(r);
    EXPECT_GT(r.stats["merged"]["crossings"].get<int>(), 0);
  }
}

TEST(Pipeline, TorusToTorusOfAnotherResolution) {
  const auto r = run(torus_grid_decomposition(8, 6, 12, 10));
  expect_invariants(r);
  EXPECT_EQ(r.invariants.genus, 1);
  EXPECT_EQ(r.stats["patches"].get<int>(), 4);
}

TEST(Pipeline, SelfMergeGivesBackTheMesh) {
  for (int which = 0; which < 2; ++which) {
    const SurfaceMesh m = which == 0 ? mesh_of(sphere_data(2)) : io::load_mesh_file(shared_data("genus0/small/cube.obj")).mesh;
    const auto r = run(octant_decomposition(m, m));
    expect_invariants(r);
    EXPECT_EQ(r.merged.n_vertices(), m.n_vertices());
    EXPECT_EQ(r.merged.n_faces(), m.n_faces());
    EXPECT_EQ(r.stats["merged"]["crossings"].get<int>(), 0);
    // The same triangles, vertex for vertex.
    std::set<std::array<int, 3>> want, got;
    auto canon = [](std::array<int, 3> t) {
      std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
      return t;
    };
    for (size_t f = 0; f < m.n_faces(); ++f) {
      const auto vs = m.vertices(Face(static_cast<int>(f)));
      want.insert(canon({vs[0].idx(), vs[1].idx(), vs[2].idx()}));
    }
    for (const auto& t : r.merged.faces) {
      got.insert(canon({r.merged.vertex_a[static_cast<size_t>(t[0])], r.merged.vertex_a[static_cast<size_t>(t[1])],
                        r.merged.vertex_a[static_cast<size_t>(t[2])]}));
    }
    EXPECT_EQ(want, got);
    for (size_t v = 0; v < r.merged.n_vertices(); ++v) {
      EXPECT_EQ(r.merged.origin[v], MergedOrigin::kVertexAB);
      EXPECT_EQ(r.merged.vertex_a[v], r.merged.vertex_b[v]);
    }
  }
}

TEST(Pipeline, ThreadsGiveTheSameResultAndCallbacksRunInOrder) {
  const auto one = run(octant_decomposition(mesh_of(octahedron_data()), mesh_of(sphere_data(2))), MappingMethod::kArea, 1);
  pipeline::PipelineOptions opt;
  opt.threads = 2;
  pipeline::RunOptions ro;
  std::vector<int> done;
  std::vector<std::pair<std::string, double>> prog;
  ro.on_patch_done = [&](int p, const MergedMesh& so_far) {
    done.push_back(p);
    EXPECT_GT(so_far.n_faces(), 0u);
  };
  ro.on_progress = [&](const std::string& s, double f) { prog.emplace_back(s, f); };
  const auto two = pipeline::run_decomposed(octant_decomposition(mesh_of(octahedron_data()), mesh_of(sphere_data(2))), opt, ro);
  EXPECT_EQ(one.merged.faces, two.merged.faces);
  EXPECT_EQ(one.merged.pos_b, two.merged.pos_b);
  EXPECT_EQ(done, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7}));
  ASSERT_FALSE(prog.empty());
  EXPECT_EQ(prog.back().first, "check");
  EXPECT_DOUBLE_EQ(prog.back().second, 1.0);
  for (const char* key : {"map", "overlay", "check", "total"}) EXPECT_TRUE(two.stats["timings_ms"].contains(key)) << key;
}

TEST(Pipeline, CancelStopsTheRun) {
  std::atomic<bool> cancel{false};
  pipeline::RunOptions ro;
  ro.cancel = &cancel;
  ro.on_patch_done = [&](int p, const MergedMesh&) {
    if (p == 2) cancel = true;
  };
  try {
    pipeline::run_decomposed(octant_decomposition(mesh_of(octahedron_data()), mesh_of(sphere_data(2))), {}, ro);
    FAIL() << "not canceled";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kCanceled);
  }
}

namespace {

// Octahedral net on real meshes: features at the extreme vertices along +-x, +-y, +-z of the
// bounding box (as 3D points), chains along the 12 octahedron edges.
FeatureSpec octahedral_spec(const SurfaceMesh& a, const SurfaceMesh& b) {
  return parse_features(test::octahedral_net(a, b));
}

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(shared_data(rel)).mesh; }

}  // namespace

TEST(Pipeline, RealPairsSpotBlub) {
  for (const auto& [fa, fb] : std::vector<std::pair<std::string, std::string>>{
           {"genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj"},
           {"genus0/small/spot_dec600.obj", "genus0/small/blub_dec600.obj"}}) {
    SCOPED_TRACE(fa + " <-> " + fb);
    const SurfaceMesh a = load(fa), b = load(fb);
    const auto r = pipeline::run(a, b, octahedral_spec(a, b));
    expect_invariants(r);
    EXPECT_EQ(r.stats["patches"].get<int>(), 8);
    EXPECT_GT(r.stats["merged"]["crossings"].get<int>(), 0);
    EXPECT_GT(r.stats["size_ratio"].get<double>(), 1.0);
    for (const char* key : {"decompose", "map", "overlay", "check", "total"}) EXPECT_TRUE(r.stats["timings_ms"].contains(key)) << key;
  }
}

// The size bar (merged faces <= 3 x input faces) on nets whose features correspond, where the
// data gives the correspondence: human_man and human_woman share their connectivity, and
// spot_loop2 is spot_triangulated after two Loop subdivisions, so its first 2,930 vertices are
// spot_triangulated's, moved by the smoothing (median 0.003 on a unit-sized cow). 12
// farthest-point-sampled vertex ids are then the same points on both meshes; the net is
// completed automatically. (The octahedral nets of the other tests put bounding-box extremes on
// unrelated parts of unrelated shapes; their patches differ up to 4x in area share between A and
// B and the merged meshes are larger.)
TEST(Pipeline, CorrespondingNetsMeetTheSizeBar) {
  for (const auto& [fa, fb] : std::vector<std::pair<std::string, std::string>>{
           {"genus0/medium/human_man.obj", "genus0/medium/human_woman.obj"},
           {"genus0/medium/spot_triangulated.obj", "genus0/large/spot_loop2.obj"}}) {
    SCOPED_TRACE(fa + " <-> " + fb);
    const SurfaceMesh a = load(fa), b = load(fb);
    ASSERT_LE(a.n_vertices(), b.n_vertices());
    std::vector<int> ids{0};
    std::vector<double> dist(a.n_vertices(), 1e300);
    for (int k = 0; k < 12; ++k) {
      const Vec3 p = a.position(Vertex(ids.back()));
      for (size_t v = 0; v < a.n_vertices(); ++v) dist[v] = std::min(dist[v], (a.position(Vertex(static_cast<int>(v))) - p).norm());
      if (k < 11) ids.push_back(static_cast<int>(std::max_element(dist.begin(), dist.end()) - dist.begin()));
    }
    nlohmann::json net{{"features", nlohmann::json::array()}, {"options", {{"complete_net", true}}}};
    for (int id : ids) net["features"].push_back({{"a", id}, {"b", id}});
    const auto r = pipeline::run(a, b, parse_features(net));
    expect_invariants(r);
    std::cout << fa << " <-> " << fb << ", 12 corresponding features: " << r.stats["patches"] << " patches, size_ratio "
              << r.stats["size_ratio"] << "\n";
    EXPECT_LE(r.stats["size_ratio"].get<double>(), 3.0);
    // Nothing to warn about: the patches are alike, and no feature sits mirror-wise (on the
    // human, feature 1 is on a toe: its chains' chords all leave up the leg, an order its
    // tangent plane cannot settle).
    EXPECT_FALSE(r.stats.contains("warnings")) << r.stats["warnings"].dump();
  }
}

TEST(Pipeline, RealSelfMergeGivesBackTheRefinedMesh) {
  const SurfaceMesh a = load("genus0/small/spot_dec300.obj");
  const auto r = pipeline::run(a, a, octahedral_spec(a, a));
  expect_invariants(r);
  EXPECT_EQ(r.stats["merged"]["crossings"].get<int>(), 0);
  EXPECT_EQ(r.merged.n_faces(), r.decomposition.mesh_a.n_faces());
  EXPECT_EQ(r.merged.n_vertices(), r.decomposition.mesh_a.n_vertices());
  for (size_t v = 0; v < r.merged.n_vertices(); ++v) EXPECT_EQ(r.merged.vertex_a[v], r.merged.vertex_b[v]);
}

// check_merged must catch every kind of broken merged mesh, not only pass good ones.
TEST(Pipeline, CheckMergedFlagsBrokenMeshes) {
  const SurfaceMesh a = load("genus0/small/spot_dec300.obj"), b = load("genus0/small/blub_dec300.obj");
  const auto r = pipeline::run(a, b, octahedral_spec(a, b));
  ASSERT_TRUE(r.invariants.ok()) << r.invariants.problem;
  const Decomposition& d = r.decomposition;
  const MergedMesh& good = r.merged;
  const MergedInvariants again = check_merged(d, good);
  EXPECT_TRUE(again.ok()) << again.problem;
  EXPECT_EQ(again.genus, 0);
  EXPECT_EQ(again.components, 1);

  {  // a missing face leaves a border
    MergedMesh m = good;
    m.faces.pop_back();
    m.face_uv.pop_back();
    m.face_patch.pop_back();
    const MergedInvariants inv = check_merged(d, m);
    EXPECT_TRUE(inv.manifold);
    EXPECT_FALSE(inv.closed);
    EXPECT_FALSE(inv.ok());
  }
  {  // a flipped face: an edge used twice in one direction
    MergedMesh m = good;
    std::swap(m.faces[10][0], m.faces[10][1]);
    const MergedInvariants inv = check_merged(d, m);
    EXPECT_FALSE(inv.manifold);
    EXPECT_NE(inv.problem.find("direction"), std::string::npos) << inv.problem;
  }
  {  // a face repeating a vertex
    MergedMesh m = good;
    m.faces[3][2] = m.faces[3][0];
    EXPECT_FALSE(check_merged(d, m).manifold);
  }
  {  // a face out of range
    MergedMesh m = good;
    m.faces[4][1] = static_cast<int>(m.n_vertices());
    EXPECT_FALSE(check_merged(d, m).manifold);
  }
  {  // a third face on an edge
    MergedMesh m = good;
    const auto t = m.faces[0];
    m.faces.push_back({t[1], t[0], t[2] == 0 ? 1 : 0});
    EXPECT_FALSE(check_merged(d, m).manifold);
  }
  {  // two far vertices glued into one: closed, every edge has two faces, but a pinched vertex
    MergedMesh m = good;
    std::vector<std::set<int>> ring(m.n_vertices());
    for (const auto& t : m.faces)
      for (int k = 0; k < 3; ++k) ring[static_cast<size_t>(t[static_cast<size_t>(k)])].insert(t[static_cast<size_t>((k + 1) % 3)]);
    const int u = m.faces[0][0];
    int w = -1;
    for (size_t v = 0; v < m.n_vertices() && w < 0; ++v) {
      bool apart = static_cast<int>(v) != u && !ring[v].count(u);
      for (int x : ring[v]) apart = apart && x != u && !ring[static_cast<size_t>(u)].count(x);
      if (apart) w = static_cast<int>(v);
    }
    ASSERT_GE(w, 0);
    for (auto& t : m.faces)
      for (int& c : t)
        if (c == w) c = u;
    const MergedInvariants inv = check_merged(d, m);
    EXPECT_FALSE(inv.manifold);
    EXPECT_NE(inv.problem.find("vertex " + std::to_string(u)), std::string::npos) << inv.problem;
  }
  {  // a second copy: two components
    MergedMesh m = good;
    const int nv = static_cast<int>(m.n_vertices());
    m.pos_a.insert(m.pos_a.end(), good.pos_a.begin(), good.pos_a.end());
    m.pos_b.insert(m.pos_b.end(), good.pos_b.begin(), good.pos_b.end());
    m.vertex_a.insert(m.vertex_a.end(), good.vertex_a.begin(), good.vertex_a.end());
    m.vertex_b.insert(m.vertex_b.end(), good.vertex_b.begin(), good.vertex_b.end());
    for (const auto& t : good.faces) m.faces.push_back({t[0] + nv, t[1] + nv, t[2] + nv});
    m.face_uv.insert(m.face_uv.end(), good.face_uv.begin(), good.face_uv.end());
    const MergedInvariants inv = check_merged(d, m);
    EXPECT_TRUE(inv.manifold);
    EXPECT_TRUE(inv.closed);
    EXPECT_EQ(inv.components, 2);
    EXPECT_FALSE(inv.ok());
  }
  {  // an unused vertex
    MergedMesh m = good;
    m.pos_a.push_back(m.pos_a[0]);
    m.pos_b.push_back(m.pos_b[0]);
    m.vertex_a.push_back(-1);
    m.vertex_b.push_back(-1);
    const MergedInvariants inv = check_merged(d, m);
    EXPECT_FALSE(inv.closed);
    EXPECT_FALSE(inv.ok());
  }
  {  // a moved vertex changes the area at A
    MergedMesh m = good;
    m.pos_a[static_cast<size_t>(m.faces[0][0])] += Vec3(0.01, 0.02, 0.03);
    const MergedInvariants inv = check_merged(d, m);
    EXPECT_GT(inv.area_error_a, 1e-9);
    EXPECT_FALSE(inv.ok());
  }
  {  // an input vertex that is not in the merged mesh
    MergedMesh m = good;
    for (int& v : m.vertex_b)
      if (v == 5) v = -1;
    EXPECT_EQ(check_merged(d, m).missing_vertices_b, 1);
  }
}

TEST(Pipeline, RealPairEveryPositiveMapping) {
  const SurfaceMesh a = load("genus0/small/spot_dec300.obj"), b = load("genus0/small/blub_dec300.obj");
  for (MappingMethod m : {MappingMethod::kMeanValue, MappingMethod::kUniform}) {
    SCOPED_TRACE(std::string(mapping_method_name(m)));
    pipeline::PipelineOptions opt;
    opt.mapping.method = m;
    expect_invariants(pipeline::run(a, b, octahedral_spec(a, b), opt));
  }
}

TEST(Pipeline, CliMorphWritesGlbAndStatsAndRejectsBadInput) {
  const std::string dir = ::testing::TempDir();
  const std::string fa = shared_data("genus0/small/spot_dec300.obj"), fb = shared_data("genus0/small/blub_dec300.obj");
  const std::string features = dir + "/morph_features.json", out = dir + "/morph_out.glb", stats = dir + "/morph_stats.json";
  {
    const SurfaceMesh a = load("genus0/small/spot_dec300.obj"), b = load("genus0/small/blub_dec300.obj");
    io::write_file(features, to_json(octahedral_spec(a, b)).dump());
  }
  const std::string cli = POLYMORPH_CLI;
  const std::string cmd = cli + " morph " + fa + " " + fb + " --features " + features + " -o " + out + " --stats " + stats +
                          " --mapping mean_value --quiet > " + dir + "/morph_stdout.json";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const auto st = nlohmann::json::parse(io::read_file(stats));
  for (const char* key : {"patches", "merged", "size_ratio", "flips", "area_error_a", "area_error_b", "area_distortion", "timings_ms"})
    EXPECT_TRUE(st.contains(key)) << key;
  EXPECT_EQ(st["mapping"], "mean_value");
  EXPECT_TRUE(st["invariants"]["ok"].get<bool>());
  EXPECT_EQ(nlohmann::json::parse(io::read_file(dir + "/morph_stdout.json")), st);
  const std::string glb = io::read_file(out);
  ASSERT_GT(glb.size(), 12u);
  EXPECT_EQ(glb.substr(0, 4), "glTF");
  // Invalid input exits 2.
  auto exit_code = [](const std::string& c) {
    const int s = std::system((c + " > /dev/null 2>&1").c_str());
    return WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  };
  EXPECT_EQ(exit_code(cli + " morph " + fa + " " + fb + " --features " + features + " -o " + out + " --mapping nope"), 2);
  EXPECT_EQ(exit_code(cli + " morph " + fa + " /nonexistent.obj --features " + features + " -o " + out), 2);
  EXPECT_EQ(exit_code(cli + " morph " + fa + " " + fb + " -o " + out), 2);
  io::write_file(dir + "/bad_features.json", "{\"features\": [{\"a\": 0}]}");
  EXPECT_EQ(exit_code(cli + " morph " + fa + " " + fb + " --features " + dir + "/bad_features.json -o " + out), 2);
}
