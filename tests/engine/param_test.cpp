#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <set>

#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/io/load.h"
#include "polymorph/param/map_patches.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {

// ---------------------------------------------------------------------------------------------
// Hand-made decompositions: features, chain paths, and patches found by flood fill.

struct ChainInput {
  int from, to;
  std::vector<Vertex> path_a, path_b;
};

/// Flood-fills the faces of `mesh` across non-chain edges; returns a region id per face.
std::vector<int> regions(const SurfaceMesh& mesh, const std::vector<std::vector<Vertex>>& paths, int& n_regions) {
  std::set<int> chain_edges;
  for (const auto& p : paths)
    for (size_t i = 0; i + 1 < p.size(); ++i) chain_edges.insert(mesh.find_edge(p[i], p[i + 1]).idx());
  std::vector<int> reg(mesh.n_faces(), -1);
  n_regions = 0;
  for (size_t s = 0; s < mesh.n_faces(); ++s) {
    if (reg[s] >= 0) continue;
    std::vector<Face> stack{Face(static_cast<int>(s))};
    reg[s] = n_regions;
    while (!stack.empty()) {
      Face f = stack.back();
      stack.pop_back();
      for (Halfedge h : mesh.halfedges(f)) {
        if (chain_edges.count(SurfaceMesh::edge(h).idx())) continue;
        Face g = mesh.face(SurfaceMesh::opposite(h));
        if (g.is_valid() && reg[static_cast<size_t>(g.idx())] < 0) {
          reg[static_cast<size_t>(g.idx())] = n_regions;
          stack.push_back(g);
        }
      }
    }
    ++n_regions;
  }
  return reg;
}

/// Sides (chain, reversed) of every region: the region left of a chain's first halfedge.
std::vector<std::vector<PatchSide>> region_sides(const SurfaceMesh& mesh, const std::vector<int>& reg, int n,
                                                 const std::vector<std::vector<Vertex>>& paths,
                                                 const std::vector<ChainInput>& chains) {
  std::vector<std::vector<PatchSide>> unordered(static_cast<size_t>(n));
  for (size_t c = 0; c < paths.size(); ++c) {
    const auto& p = paths[c];
    const Halfedge h = mesh.find_halfedge(p[0], p[1]);
    unordered[static_cast<size_t>(reg[static_cast<size_t>(mesh.face(h).idx())])].push_back({static_cast<int>(c), false});
    unordered[static_cast<size_t>(reg[static_cast<size_t>(mesh.face(SurfaceMesh::opposite(h)).idx())])].push_back(
        {static_cast<int>(c), true});
  }
  // Order each region's sides into a cycle by matching features.
  std::vector<std::vector<PatchSide>> out;
  for (auto& u : unordered) {
    std::vector<PatchSide> cyc{u[0]};
    std::vector<bool> used(u.size(), false);
    used[0] = true;
    auto end_of = [&](PatchSide s) { return s.reversed ? chains[static_cast<size_t>(s.chain)].from : chains[static_cast<size_t>(s.chain)].to; };
    auto start_of = [&](PatchSide s) { return s.reversed ? chains[static_cast<size_t>(s.chain)].to : chains[static_cast<size_t>(s.chain)].from; };
    for (size_t k = 1; k < u.size(); ++k)
      for (size_t i = 0; i < u.size(); ++i)
        if (!used[i] && start_of(u[i]) == end_of(cyc.back())) {
          used[i] = true;
          cyc.push_back(u[i]);
          break;
        }
    EXPECT_EQ(cyc.size(), u.size());
    out.push_back(cyc);
  }
  return out;
}

Decomposition make_decomposition(SurfaceMesh a, SurfaceMesh b, std::vector<Vertex> fa, std::vector<Vertex> fb,
                                 const std::vector<ChainInput>& chains) {
  Decomposition d;
  d.mesh_a = std::move(a);
  d.mesh_b = std::move(b);
  d.feature_a = std::move(fa);
  d.feature_b = std::move(fb);
  std::vector<std::vector<Vertex>> pa, pb;
  for (const auto& c : chains) {
    d.chains.push_back(Chain{c.from, c.to, c.path_a, c.path_b, false});
    pa.push_back(c.path_a);
    pb.push_back(c.path_b);
  }
  int na = 0, nb = 0;
  const auto ra = regions(d.mesh_a, pa, na), rb = regions(d.mesh_b, pb, nb);
  EXPECT_EQ(na, nb);
  auto sa = region_sides(d.mesh_a, ra, na, pa, chains), sb = region_sides(d.mesh_b, rb, nb, pb, chains);
  // Region i of A corresponds to the region of B with the same set of sides.
  auto key = [](std::vector<PatchSide> s) {
    std::set<std::pair<int, bool>> k;
    for (auto x : s) k.insert({x.chain, x.reversed});
    return k;
  };
  std::vector<int> b_of_a(static_cast<size_t>(na), -1);
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      if (key(sa[static_cast<size_t>(i)]) == key(sb[static_cast<size_t>(j)])) b_of_a[static_cast<size_t>(i)] = j;
  std::vector<int> a_of_b(static_cast<size_t>(nb), -1);
  for (int i = 0; i < na; ++i) {
    EXPECT_GE(b_of_a[static_cast<size_t>(i)], 0);
    a_of_b[static_cast<size_t>(b_of_a[static_cast<size_t>(i)])] = i;
  }
  d.patches.resize(static_cast<size_t>(na));
  for (int i = 0; i < na; ++i) d.patches[static_cast<size_t>(i)].sides = sa[static_cast<size_t>(i)];
  d.face_patch_a = ra;
  d.face_patch_b.resize(rb.size());
  for (size_t f = 0; f < ra.size(); ++f) d.patches[static_cast<size_t>(ra[f])].faces_a.push_back(Face(static_cast<int>(f)));
  for (size_t f = 0; f < rb.size(); ++f) {
    d.face_patch_b[f] = a_of_b[static_cast<size_t>(rb[f])];
    d.patches[static_cast<size_t>(d.face_patch_b[f])].faces_b.push_back(Face(static_cast<int>(f)));
  }
  return d;
}

/// Vertices of a sphere-like mesh on the quarter great circle from axis vertex `a` to `b`
/// (ids 0..5 as in octahedron_data), sorted from a to b.
std::vector<Vertex> arc_path(const SurfaceMesh& m, int a, int b) {
  const Vec3 pa = m.position(Vertex(a)), pb = m.position(Vertex(b));
  const Vec3 n = pa.cross(pb);
  std::vector<std::pair<double, Vertex>> vs;
  for (size_t v = 0; v < m.n_vertices(); ++v) {
    const Vec3& p = m.position(Vertex(static_cast<int>(v)));
    if (p.dot(n) != 0.0 || p.dot(pa) < 0 || p.dot(pb) < 0) continue;
    vs.push_back({std::atan2(p.dot(pb), p.dot(pa)), Vertex(static_cast<int>(v))});
  }
  std::sort(vs.begin(), vs.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  std::vector<Vertex> path;
  for (auto& [ang, v] : vs) path.push_back(v);
  return path;
}

/// The 12 octahedron edges as chains between the 6 axis features of two sphere-like meshes.
Decomposition octahedral(SurfaceMesh a, SurfaceMesh b) {
  const int edges[12][2] = {{0, 2}, {2, 1}, {1, 3}, {3, 0}, {0, 4}, {2, 4}, {1, 4}, {3, 4}, {0, 5}, {2, 5}, {1, 5}, {3, 5}};
  std::vector<ChainInput> chains;
  for (auto& e : edges) chains.push_back({e[0], e[1], arc_path(a, e[0], e[1]), arc_path(b, e[0], e[1])});
  std::vector<Vertex> f;
  for (int i = 0; i < 6; ++i) f.push_back(Vertex(i));
  return make_decomposition(std::move(a), std::move(b), f, f, chains);
}

/// A sphere with extra vertices: some faces split inside (projected to the sphere or not),
/// and optionally chain edges split (collinear chain vertices).
SurfaceMesh perturbed_sphere(int levels, int n_splits, unsigned seed, bool slivers, bool nested = false) {
  SurfaceMesh m = mesh_of(sphere_data(levels));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.05, 0.9);
  const size_t n0 = m.n_faces();
  std::set<int> done;
  for (int k = 0; k < n_splits; ++k) {
    // Slivers are cut from distinct original faces (a sliver of a sliver would be degenerate
    // beyond double precision in 3D already).
    const Face f(static_cast<int>(rng() % (slivers && !nested ? n0 : m.n_faces())));
    if (slivers && !nested && !done.insert(f.idx()).second) continue;
    Vec3 bary;
    if (slivers) {
      const double e = 1e-7 * (1 + k % 5);
      bary = Vec3(0.5 - e / 2, 0.5 - e / 2, e);  // almost on an edge: two slivers
    } else {
      const double x = u(rng), y = u(rng) * (1 - x);
      bary = Vec3(x, y, 1 - x - y);
    }
    const Vertex v = m.split_face(f, bary);
    if (!slivers && k % 2 == 0) m.position(v).normalize();
  }
  return m;
}

double polygon_area(const std::vector<Vec2>& c) {
  double a = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    const Vec2& p = c[i];
    const Vec2& q = c[(i + 1) % c.size()];
    a += 0.5 * (p.x() * q.y() - p.y() * q.x());
  }
  return a;
}

/// Independent checks of one mapped side against the decomposition.
void check_side(const Decomposition& d, const PatchMap& pm, bool b) {
  const MappedPatchSide& s = b ? pm.b : pm.a;
  const SurfaceMesh& mesh = b ? d.mesh_b : d.mesh_a;
  const Patch& patch = d.patches[static_cast<size_t>(pm.patch)];
  const auto& pfaces = b ? patch.faces_b : patch.faces_a;
  SCOPED_TRACE("patch " + std::to_string(pm.patch) + (b ? " b" : " a"));
  ASSERT_EQ(s.uv.size(), s.vertices.size());
  ASSERT_EQ(s.triangles.size(), s.faces.size());
  EXPECT_EQ(std::set<Face>(s.faces.begin(), s.faces.end()), std::set<Face>(pfaces.begin(), pfaces.end()));
  // Every triangle strictly counter-clockwise (exact test) and the areas fill the polygon:
  // with the boundary on the convex polygon, this means the map is a bijection.
  double area = 0;
  for (size_t t = 0; t < s.triangles.size(); ++t) {
    const auto& tri = s.triangles[t];
    const auto fv = mesh.vertices(s.faces[t]);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(s.vertices[static_cast<size_t>(tri[static_cast<size_t>(k)])], fv[static_cast<size_t>(k)]);
    const Vec2 &p = s.uv[static_cast<size_t>(tri[0])], &q = s.uv[static_cast<size_t>(tri[1])], &r = s.uv[static_cast<size_t>(tri[2])];
    ASSERT_EQ(orientation_2d(p, q, r), 1) << "triangle " << t;
    area += 0.5 * ((q - p).x() * (r - p).y() - (q - p).y() * (r - p).x());
  }
  EXPECT_NEAR(area, polygon_area(pm.corners), 1e-9);
  // Boundary: on the polygon, by forward chain parameter; corners on corners.
  const size_t n = pm.corners.size();
  ASSERT_EQ(pm.sides.size(), n);
  ASSERT_EQ(s.boundary.size(), s.boundary_side.size());
  ASSERT_EQ(s.boundary.size(), s.boundary_chain_t.size());
  int corners_seen = 0;
  for (size_t i = 0; i < s.boundary.size(); ++i) {
    const int side = s.boundary_side[i];
    const PolygonSide& ps = pm.sides[static_cast<size_t>(side)];
    const double t = s.boundary_chain_t[i];
    EXPECT_GE(t, ps.t0);
    EXPECT_LE(t, ps.t1);
    const double f = ps.reversed ? (ps.t1 - t) / (ps.t1 - ps.t0) : (t - ps.t0) / (ps.t1 - ps.t0);
    const Vec2 expect = pm.corners[static_cast<size_t>(side)] + f * (pm.corners[(static_cast<size_t>(side) + 1) % n] - pm.corners[static_cast<size_t>(side)]);
    EXPECT_LT((s.uv[static_cast<size_t>(s.boundary[i])] - expect).norm(), 1e-14);
    if (f == 0.0) {
      ++corners_seen;
      EXPECT_EQ(s.uv[static_cast<size_t>(s.boundary[i])], pm.corners[static_cast<size_t>(side)]);
    }
    // The vertex really lies on that chain, with that arc-length parameter.
    const Chain& ch = d.chains[static_cast<size_t>(ps.chain)];
    const auto& path = b ? ch.path_b : ch.path_a;
    const auto it = std::find(path.begin(), path.end(), s.vertices[static_cast<size_t>(s.boundary[i])]);
    ASSERT_NE(it, path.end());
    double before = 0, total = 0;
    for (size_t k = 0; k + 1 < path.size(); ++k) {
      const double l = (mesh.position(path[k + 1]) - mesh.position(path[k])).norm();
      if (static_cast<long>(k) < it - path.begin()) before += l;
      total += l;
    }
    if (n == patch.sides.size()) {
      EXPECT_NEAR(t, before / total, 1e-12);  // no extra corners: plain arc length
    }
  }
  EXPECT_EQ(corners_seen, static_cast<int>(n));
  EXPECT_EQ(s.boundary.front(), 0);
  EXPECT_EQ(s.boundary_side.front(), 0);
  // Stats agree with an independent recount.
  const PatchMapStats& st = b ? pm.stats_b : pm.stats_a;
  EXPECT_EQ(st.flips, 0);
  EXPECT_TRUE(std::isfinite(st.area_distortion));
  EXPECT_GE(st.area_distortion, 0.0);
  EXPECT_TRUE(std::isfinite(st.angle_distortion));
}

/// The refined decomposition stays consistent: faces partitioned into patches, chains are
/// edge paths, meshes intact.
void check_decomposition(const Decomposition& d) {
  for (int m = 0; m < 2; ++m) {
    const SurfaceMesh& mesh = m ? d.mesh_b : d.mesh_a;
    EXPECT_NO_THROW(mesh.check_integrity());
    const auto& fp = m ? d.face_patch_b : d.face_patch_a;
    ASSERT_EQ(fp.size(), mesh.n_faces());
    size_t total = 0;
    for (size_t p = 0; p < d.patches.size(); ++p) {
      const auto& faces = m ? d.patches[p].faces_b : d.patches[p].faces_a;
      total += faces.size();
      for (Face f : faces) EXPECT_EQ(fp[static_cast<size_t>(f.idx())], static_cast<int>(p));
    }
    EXPECT_EQ(total, mesh.n_faces());
    for (const Chain& c : d.chains) {
      const auto& path = m ? c.path_b : c.path_a;
      for (size_t i = 0; i + 1 < path.size(); ++i) EXPECT_TRUE(mesh.find_halfedge(path[i], path[i + 1]).is_valid());
    }
  }
}

void check_all(const Decomposition& d, const std::vector<PatchMap>& maps) {
  check_decomposition(d);
  ASSERT_EQ(maps.size(), d.patches.size());
  for (const PatchMap& pm : maps) {
    EXPECT_GE(pm.corners.size(), 3u);
    check_side(d, pm, false);
    check_side(d, pm, true);
  }
  // Both patches beside a chain give its vertices the same parameters.
  for (int m = 0; m < 2; ++m) {
    std::map<std::pair<int, int>, double> seen;  // (chain, vertex) -> t
    for (const PatchMap& pm : maps) {
      const MappedPatchSide& s = m ? pm.b : pm.a;
      for (size_t i = 0; i < s.boundary.size(); ++i) {
        const int chain = pm.sides[static_cast<size_t>(s.boundary_side[i])].chain;
        const double t = s.boundary_chain_t[i];
        if (t == 0.0 || t == 1.0) continue;  // features: a loop chain has both at one vertex
        const auto key = std::make_pair(chain, s.vertices[static_cast<size_t>(s.boundary[i])].idx());
        const auto [it, fresh] = seen.emplace(key, s.boundary_chain_t[i]);
        if (!fresh) {
          EXPECT_EQ(it->second, s.boundary_chain_t[i]) << "chain " << chain;
        }
      }
    }
  }
}

/// Sum over patches of L_A L_B / polygon area (2D edge lengths): the expected number of
/// crossings in the overlay of two unrelated triangulations is about 2/pi times this.
double crossing_estimate(const std::vector<PatchMap>& maps) {
  auto length = [](const MappedPatchSide& s) {
    double l = 0;  // interior edges are seen twice, boundary edges once (a constant)
    for (const auto& t : s.triangles)
      for (int c = 0; c < 3; ++c)
        l += (s.uv[static_cast<size_t>(t[static_cast<size_t>(c)])] - s.uv[static_cast<size_t>(t[static_cast<size_t>((c + 1) % 3)])]).norm();
    return 0.5 * l;
  };
  double sum = 0;
  for (const auto& pm : maps) {
    const double n = static_cast<double>(pm.corners.size());
    const double area = 0.5 * n * std::sin(2.0 * std::numbers::pi / n);
    sum += length(pm.a) * length(pm.b) / area;
  }
  return sum;
}

double summed_distortion(const std::vector<PatchMap>& maps) {
  double s = 0;
  for (const auto& pm : maps) s += pm.stats_a.area_distortion + pm.stats_b.area_distortion;
  return s;
}

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(shared_data(rel)).mesh; }

const auto& kRealPairs = kRealOctahedralPairs;

Decomposition real_decomposition(const std::pair<std::string, std::string>& pair) {
  const SurfaceMesh a = load(pair.first), b = load(pair.second);
  return decompose(a, b, parse_features(octahedral_net(a, b)));
}

const MappingMethod kPositive[] = {MappingMethod::kUniform, MappingMethod::kMeanValue, MappingMethod::kArea};

}  // namespace

TEST(Mapping, ParsesMethodNames) {
  for (auto m : {MappingMethod::kArea, MappingMethod::kMeanValue, MappingMethod::kUniform, MappingMethod::kHarmonic})
    EXPECT_EQ(parse_mapping_method(mapping_method_name(m)), m);
  try {
    parse_mapping_method("lscm");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidArgument);
  }
  EXPECT_EQ(MappingOptions{}.method, MappingMethod::kArea);
}

TEST(Mapping, OrientationIsExact) {
  EXPECT_EQ(orientation_2d({0, 0}, {1, 0}, {0, 1}), 1);
  EXPECT_EQ(orientation_2d({0, 0}, {0, 1}, {1, 0}), -1);
  // Points on a line that floating-point evaluation gets wrong.
  const Vec2 p(0.5, 0.5), q(12, 12), r(24, 24);
  EXPECT_EQ(orientation_2d(p, q, r), 0);
  const Vec2 a(0.1, 0.1), b(0.3, 0.3);
  const Vec2 c = a + 3.0 * (b - a) / 2.0;  // nearly collinear: the sign is decided exactly
  EXPECT_EQ(orientation_2d(a, b, c), -orientation_2d(a, c, b));
}

TEST(Mapping, OctahedralSpheresEveryPositiveMethod) {
  for (MappingMethod method : kPositive) {
    SCOPED_TRACE(std::string(mapping_method_name(method)));
    Decomposition d = octahedral(mesh_of(sphere_data(2)), perturbed_sphere(3, 60, 7, false));
    ASSERT_EQ(d.patches.size(), 8u);
    const auto maps = map_patches(d, {.method = method});
    check_all(d, maps);
    for (const auto& pm : maps) {
      EXPECT_EQ(pm.corners.size(), 3u);
      EXPECT_EQ(pm.stats_a.flips + pm.stats_b.flips, 0);
    }
  }
}

TEST(Mapping, AreaBeatsMeanValueOnSpheres) {
  Decomposition d1 = octahedral(perturbed_sphere(2, 40, 3, false), perturbed_sphere(3, 200, 11, false));
  Decomposition d2 = d1;
  const auto mv = map_patches(d1, {.method = MappingMethod::kMeanValue});
  const auto ar = map_patches(d2, {.method = MappingMethod::kArea});
  check_all(d2, ar);
  int iterations = 0;
  for (const auto& pm : ar) iterations += pm.stats_a.iterations + pm.stats_b.iterations;
  EXPECT_GT(iterations, 0);
  EXPECT_LT(summed_distortion(ar), summed_distortion(mv));
  const auto j = mapping_stats_json(ar, MappingMethod::kArea);
  EXPECT_EQ(j["method"], "area");
  EXPECT_EQ(j["flips"], 0);
  EXPECT_EQ(j["patches"].size(), ar.size());
  EXPECT_NEAR(j["area_distortion_sum"].get<double>(), summed_distortion(ar), 1e-12);
  EXPECT_EQ(j["patches"][0]["a"]["triangles"], ar[0].a.triangles.size());
}

TEST(Mapping, SelfMergeGivesIdenticalMaps) {
  Decomposition d = octahedral(perturbed_sphere(2, 30, 5, false), perturbed_sphere(2, 30, 5, false));
  const auto maps = map_patches(d);
  check_all(d, maps);
  for (const auto& pm : maps) {
    ASSERT_EQ(pm.a.uv.size(), pm.b.uv.size());
    for (size_t i = 0; i < pm.a.uv.size(); ++i) {
      EXPECT_EQ(pm.a.vertices[i], pm.b.vertices[i]);
      EXPECT_EQ(pm.a.uv[i], pm.b.uv[i]);
    }
    EXPECT_EQ(pm.a.boundary_chain_t, pm.b.boundary_chain_t);
  }
}

TEST(Mapping, SingleTrianglePatchesWithoutInteriorVertices) {
  // Octahedron: 8 patches of one triangle; sphere level 1: 4 triangles, no interior vertex.
  Decomposition d = octahedral(mesh_of(octahedron_data()), mesh_of(sphere_data(1)));
  const auto maps = map_patches(d, {.method = MappingMethod::kArea});
  check_all(d, maps);
  for (const auto& pm : maps) {
    EXPECT_EQ(pm.a.triangles.size(), 1u);
    EXPECT_EQ(pm.a.vertices.size(), pm.a.boundary.size());
    EXPECT_EQ(pm.b.vertices.size(), pm.b.boundary.size());
  }
}

TEST(Mapping, SliversAndCollinearChainEdges) {
  SurfaceMesh b = perturbed_sphere(3, 80, 13, true);
  // Split some chain edges of B at their middle: exactly collinear chain vertices.
  for (auto [x, y] : {std::pair{0, 2}, {2, 1}, {0, 4}}) {
    const auto path = arc_path(b, x, y);
    b.split_edge(b.find_edge(path[1], path[2]), 0.5);
    b.split_edge(b.find_edge(path[3], path[4]), 1e-3);
  }
  for (MappingMethod method : kPositive) {
    SCOPED_TRACE(std::string(mapping_method_name(method)));
    Decomposition d = octahedral(mesh_of(sphere_data(2)), b);
    const auto maps = map_patches(d, {.method = method});
    check_all(d, maps);
  }
}

TEST(Mapping, SplitsEdgesAndTrianglesAlongOneSide) {
  // Octahedron with the equator features +x, +y, -x, -y; the chain +x -> +y detours over +z,
  // so face (+x, +y, +z) has all corners on one side and edge +x +y joins two corners of it.
  SurfaceMesh a = mesh_of(octahedron_data());
  SurfaceMesh b = mesh_of(sphere_data(1));
  auto path_b = [&](int p, int q) { return arc_path(b, p, q); };
  auto concat = [](std::vector<Vertex> x, const std::vector<Vertex>& y) {
    x.insert(x.end(), y.begin() + 1, y.end());
    return x;
  };
  std::vector<ChainInput> chains = {
      {0, 1, {Vertex(0), Vertex(4), Vertex(2)}, concat(path_b(0, 4), path_b(4, 2))},
      {1, 2, {Vertex(2), Vertex(1)}, path_b(2, 1)},
      {2, 3, {Vertex(1), Vertex(3)}, path_b(1, 3)},
      {3, 0, {Vertex(3), Vertex(0)}, path_b(3, 0)},
  };
  const std::vector<Vertex> f{Vertex(0), Vertex(2), Vertex(1), Vertex(3)};
  for (MappingMethod method : kPositive) {
    Decomposition d = make_decomposition(a, b, f, f, chains);
    ASSERT_EQ(d.patches.size(), 2u);
    const size_t faces_before = d.mesh_a.n_faces();
    const double area_before = d.mesh_a.surface_area();
    const MappingPlan plan = prepare_for_mapping(d);
    EXPECT_GE(plan.split_interior_edges, 2);  // edge +x +y on A, its counterpart on B
    EXPECT_GT(d.mesh_a.n_faces(), faces_before);
    EXPECT_NEAR(d.mesh_a.surface_area(), area_before, 1e-12);
    std::vector<PatchMap> maps;
    for (int p = 0; p < 2; ++p) maps.push_back(map_patch(d, plan, p, {.method = method}));
    check_all(d, maps);
  }
}

TEST(Mapping, TwoChainPatchesGetAThirdCorner) {
  // Features at +z and -z, chains along the meridians through +x and -x: two hemispheres
  // bounded by 2 chains each.
  SurfaceMesh a = mesh_of(sphere_data(2));
  SurfaceMesh b = perturbed_sphere(3, 50, 17, false);
  auto meridian = [](const SurfaceMesh& m, int eq) {
    auto p = arc_path(m, 4, eq);
    auto q = arc_path(m, eq, 5);
    p.insert(p.end(), q.begin() + 1, q.end());
    return p;
  };
  std::vector<ChainInput> chains = {{0, 1, meridian(a, 0), meridian(b, 0)}, {0, 1, meridian(a, 1), meridian(b, 1)}};
  for (MappingMethod method : kPositive) {
    Decomposition d = make_decomposition(a, b, {Vertex(4), Vertex(5)}, {Vertex(4), Vertex(5)}, chains);
    ASSERT_EQ(d.patches.size(), 2u);
    const MappingPlan plan = prepare_for_mapping(d);
    int knots = 0;
    for (const auto& cp : plan.chains) knots += static_cast<int>(cp.knots.size()) - 2;
    EXPECT_EQ(knots, 1);  // one extra corner serves both hemispheres
    std::vector<PatchMap> maps;
    for (int p = 0; p < 2; ++p) maps.push_back(map_patch(d, plan, p, {.method = method}));
    check_all(d, maps);
    for (const auto& pm : maps) {
      EXPECT_EQ(pm.corners.size(), 3u);
      // The extra corner is the same relative arc length on A and B: a knot vertex of both.
      for (const auto& s : pm.sides) EXPECT_LT(s.t0, s.t1);
    }
    for (size_t c = 0; c < plan.chains.size(); ++c) {
      const auto& cp = plan.chains[c];
      for (size_t k = 0; k < cp.knots.size(); ++k) {
        EXPECT_EQ(cp.t_a[static_cast<size_t>(cp.knot_index_a[k])], cp.knots[k]);
        EXPECT_EQ(cp.t_b[static_cast<size_t>(cp.knot_index_b[k])], cp.knots[k]);
      }
    }
  }
}

TEST(Mapping, LoopChainPatchesGetTwoCorners) {
  // One feature at +x and one loop chain along the equator: two hemispheres of one chain.
  SurfaceMesh a = mesh_of(sphere_data(2));
  SurfaceMesh b = perturbed_sphere(2, 20, 19, false);
  auto equator = [](const SurfaceMesh& m) {
    std::vector<Vertex> p;
    for (auto [x, y] : {std::pair{0, 2}, {2, 1}, {1, 3}, {3, 0}}) {
      auto q = arc_path(m, x, y);
      p.insert(p.end(), q.begin() + (p.empty() ? 0 : 1), q.end());
    }
    return p;
  };
  Decomposition d = make_decomposition(a, b, {Vertex(0)}, {Vertex(0)}, {{0, 0, equator(a), equator(b)}});
  ASSERT_EQ(d.patches.size(), 2u);
  const auto maps = map_patches(d);
  check_all(d, maps);
  for (const auto& pm : maps) ASSERT_EQ(pm.corners.size(), 3u);
  const auto& kn = maps[0].sides;
  std::set<double> ts;
  for (const auto& s : kn) ts.insert(s.t0), ts.insert(s.t1);
  EXPECT_EQ(ts.size(), 4u);  // 0, ~1/3, ~2/3, 1
}

TEST(Mapping, HarmonicOnNiceSpheresAndRefusalNamesThePatch) {
  Decomposition d = octahedral(mesh_of(sphere_data(2)), mesh_of(sphere_data(3)));
  const auto maps = map_patches(d, {.method = MappingMethod::kHarmonic});
  check_all(d, maps);
  // Off-sphere split vertices make obtuse triangles with negative cotangent weights: the
  // harmonic map of one patch inverts triangles and is refused (the other methods are fine).
  const Decomposition bad = octahedral(perturbed_sphere(4, 100, 3, false), perturbed_sphere(3, 300, 4, false));
  try {
    Decomposition copy = bad;
    map_patches(copy, {.method = MappingMethod::kHarmonic});
    FAIL() << "harmonic map accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kMappingFailed);
    EXPECT_NE(std::string(e.what()).find("patch "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("inverts"), std::string::npos) << e.what();
  }
  for (MappingMethod method : kPositive) {
    Decomposition copy = bad;
    check_all(copy, map_patches(copy, {.method = method}));
  }
}

TEST(Mapping, RejectsInconsistentDecompositions) {
  Decomposition d = octahedral(mesh_of(sphere_data(1)), mesh_of(sphere_data(1)));
  Decomposition broken = d;
  broken.face_patch_a.pop_back();
  EXPECT_THROW(map_patches(broken), Error);
  broken = d;
  std::swap(broken.patches[0].sides[0], broken.patches[0].sides[1]);  // not a cycle in order
  try {
    map_patches(broken);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kMappingFailed);
    EXPECT_NE(std::string(e.what()).find("patch 0"), std::string::npos);
  }
}

TEST(Mapping, NestedSliversNeverReturnAnInvertedMap) {
  // Slivers cut from slivers: heights of 1e-14 relative, at the limit of double precision.
  // Mean-value weights may then flip numerically: that must be an error, never a result. The
  // area mapping rejects reweighting iterates that flip, so it
  // always gives a map (from Tutte's weights when the symmetrized mean-value start flips).
  // Every returned map is valid.
  int failures = 0, fallbacks = 0, rejected_or_accepted = 0;
  for (unsigned seed : {13u, 29u, 31u}) {
    const Decomposition base = octahedral(mesh_of(sphere_data(2)), perturbed_sphere(3, 120, seed, true, true));
    for (MappingMethod method : kPositive) {
      Decomposition d = base;
      try {
        const auto maps = map_patches(d, {.method = method, .area_iterations = 8});
        check_all(d, maps);
        for (const auto& pm : maps) {
          fallbacks += pm.stats_b.started_from_uniform;
          rejected_or_accepted += pm.stats_b.iterations;
        }
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ErrorCode::kMappingFailed) << e.what();
        EXPECT_NE(method, MappingMethod::kArea) << e.what();
        ++failures;
      }
    }
  }
  EXPECT_GT(rejected_or_accepted, 0);  // the reweighting ran on these inputs
  RecordProperty("mean_value_failures", failures);
  RecordProperty("area_fallbacks", fallbacks);
}

TEST(Mapping, RealPairsEveryPositiveMethodAndAreaBeatsMeanValue) {
  double sum_area = 0, sum_mv = 0;
  double len_area = 0, len_mv = 0, len_uniform = 0;
  for (const auto& pair : kRealPairs) {
    SCOPED_TRACE(pair.first + " <-> " + pair.second);
    const Decomposition base = real_decomposition(pair);
    ASSERT_EQ(base.patches.size(), 8u);
    for (MappingMethod method : kPositive) {
      SCOPED_TRACE(std::string(mapping_method_name(method)));
      Decomposition d = base;
      const auto maps = map_patches(d, {.method = method});
      check_all(d, maps);
      EXPECT_EQ(mapping_stats_json(maps, method)["flips"], 0);
      if (method == MappingMethod::kArea) sum_area += summed_distortion(maps), len_area += crossing_estimate(maps);
      if (method == MappingMethod::kMeanValue) sum_mv += summed_distortion(maps), len_mv += crossing_estimate(maps);
      if (method == MappingMethod::kUniform) len_uniform += crossing_estimate(maps);
    }
  }
  RecordProperty("area_distortion_area", std::to_string(sum_area));
  RecordProperty("area_distortion_mean_value", std::to_string(sum_mv));
  EXPECT_LT(sum_area, sum_mv);
  // Tutte's map has the shortest 2D edges (the fewest overlay crossings); area preservation
  // costs edge length.
  RecordProperty("crossing_estimate_area", std::to_string(len_area));
  RecordProperty("crossing_estimate_mean_value", std::to_string(len_mv));
  RecordProperty("crossing_estimate_uniform", std::to_string(len_uniform));
  EXPECT_LT(len_uniform, len_area);
  EXPECT_LT(len_uniform, len_mv);
}

TEST(Mapping, RealPairHarmonicIsValidOrRefused) {
  // Cotangent weights turn negative on real meshes; whatever happens, no inverted map.
  for (const auto& pair : kRealPairs) {
    Decomposition d = real_decomposition(pair);
    try {
      check_all(d, map_patches(d, {.method = MappingMethod::kHarmonic}));
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ErrorCode::kMappingFailed);
      EXPECT_NE(std::string(e.what()).find("harmonic"), std::string::npos) << e.what();
    }
  }
}

TEST(Mapping, RealSelfPairGivesIdenticalMaps) {
  const SurfaceMesh a = load("genus0/small/spot_dec600.obj");
  Decomposition d = decompose(a, a, parse_features(octahedral_net(a, a)));
  const auto maps = map_patches(d);
  check_all(d, maps);
  for (const auto& pm : maps) {
    EXPECT_EQ(pm.a.vertices, pm.b.vertices);
    EXPECT_EQ(pm.a.uv, pm.b.uv);
  }
}

TEST(Mapping, DenseNetsOnBlobs) {
  // Many small patches (some with few interior vertices) on two different star-shaped blobs.
  const SurfaceMesh a = mesh_of(blob_data(12, 3)), b = mesh_of(blob_data(9, 8));
  for (int count : {12, 30}) {
    const Decomposition base = decompose(a, b, parse_features(dense_net(a, b, count)));
    ASSERT_GT(base.patches.size(), 8u);
    for (MappingMethod method : kPositive) {
      SCOPED_TRACE(std::to_string(count) + " features, " + std::string(mapping_method_name(method)));
      Decomposition d = base;
      check_all(d, map_patches(d, {.method = method}));
    }
  }
}

TEST(Mapping, ExtraCornerOnAChainSharedWithATriangularPatch) {
  // Features +z, -z, +x; chains: the meridians through +y and -y, and +z -> +x -> -z. The
  // half x < 0 has only 2 chains and gets an extra corner on a meridian that also bounds a
  // 3-chain patch, for which that corner is an ordinary side vertex.
  SurfaceMesh a = mesh_of(sphere_data(2));
  SurfaceMesh b = perturbed_sphere(3, 40, 21, false);
  auto join = [](const SurfaceMesh& m, int x, int mid, int y) {
    auto p = arc_path(m, x, mid);
    auto q = arc_path(m, mid, y);
    p.insert(p.end(), q.begin() + 1, q.end());
    return p;
  };
  std::vector<ChainInput> chains = {{0, 1, join(a, 4, 2, 5), join(b, 4, 2, 5)},
                                    {0, 2, arc_path(a, 4, 0), arc_path(b, 4, 0)},
                                    {2, 1, arc_path(a, 0, 5), arc_path(b, 0, 5)},
                                    {0, 1, join(a, 4, 3, 5), join(b, 4, 3, 5)}};
  const std::vector<Vertex> f{Vertex(4), Vertex(5), Vertex(0)};
  for (MappingMethod method : kPositive) {
    Decomposition d = make_decomposition(a, b, f, f, chains);
    ASSERT_EQ(d.patches.size(), 3u);
    const auto maps = map_patches(d, {.method = method});
    check_all(d, maps);
    int deficient = 0;
    for (size_t p = 0; p < maps.size(); ++p) {
      EXPECT_EQ(maps[p].corners.size(), 3u);
      deficient += d.patches[p].sides.size() == 2;
    }
    EXPECT_EQ(deficient, 1);
  }
}
