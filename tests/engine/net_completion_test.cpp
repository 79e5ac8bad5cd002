#include <gtest/gtest.h>

#include <set>

#include "fixtures.h"
#include "merged_checks.h"
#include "polymorph/features/net_completion.h"
#include "polymorph/io/load.h"
#include "polymorph/pipeline/pipeline.h"

using namespace polymorph;
using namespace polymorph::test;

namespace {

/// Farthest-point sampling of n directions on A (deterministic: starts at the vertex farthest
/// from the bounding-box centre); each feature on B is B's vertex nearest to the same direction.
struct Picked {
  std::vector<Vertex> a, b;
};

/// Farthest-point sampling of n vertices of A (deterministic: starts at the vertex farthest from
/// the bounding-box centre); the feature on B is B's vertex nearest to the same point after
/// mapping A's bounding box onto B's. Candidates whose B vertex is taken already are skipped.
Picked farthest_points(const SurfaceMesh& a, const SurfaceMesh& b, int n) {
  auto bbox = [](const SurfaceMesh& m) {
    Vec3 lo = m.positions()[0], hi = lo;
    for (const auto& p : m.positions()) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    return std::make_pair(lo, hi);
  };
  const auto [alo, ahi] = bbox(a);
  const auto [blo, bhi] = bbox(b);
  auto to_b = [&](const Vec3& p) {
    Vec3 q;
    for (int k = 0; k < 3; ++k) q[k] = blo[k] + (p[k] - alo[k]) / (ahi[k] - alo[k]) * (bhi[k] - blo[k]);
    return q;
  };
  auto nearest_b = [&](const Vec3& q) {
    size_t best = 0;
    for (size_t v = 1; v < b.n_vertices(); ++v)
      if ((b.positions()[v] - q).squaredNorm() < (b.positions()[best] - q).squaredNorm()) best = v;
    return Vertex(static_cast<int>(best));
  };
  Picked p;
  const Vec3 ca = 0.5 * (alo + ahi);
  std::vector<double> d(a.n_vertices(), 1e300);
  size_t cur = 0;
  for (size_t v = 0; v < a.n_vertices(); ++v)
    if ((a.positions()[v] - ca).norm() > (a.positions()[cur] - ca).norm()) cur = v;
  while (static_cast<int>(p.a.size()) < n) {
    const Vertex vb = nearest_b(to_b(a.positions()[cur]));
    const bool taken = std::find(p.b.begin(), p.b.end(), vb) != p.b.end();
    if (!taken) {
      p.a.push_back(Vertex(static_cast<int>(cur)));
      p.b.push_back(vb);
    }
    d[cur] = 0;
    size_t next = 0;
    double best = -1;
    for (size_t v = 0; v < a.n_vertices(); ++v) {
      if (!taken) d[v] = std::min(d[v], (a.positions()[v] - a.positions()[cur]).norm());
      if (d[v] > best) {
        best = d[v];
        next = v;
      }
    }
    if (best <= 0) break;
    cur = next;
  }
  return p;
}

void expect_triangulation(const features::CompletedNet& net, int n, int genus) {
  const int faces = genus == 0 ? 2 * n - 4 : 2 * n;
  EXPECT_EQ(static_cast<int>(net.triangles.size()), faces);
  EXPECT_EQ(static_cast<int>(net.chains.size()), faces * 3 / 2);
  std::set<std::pair<int, int>> uniq;
  for (const auto& c : net.chains) uniq.insert({std::min(c[0], c[1]), std::max(c[0], c[1])});
  EXPECT_EQ(uniq.size(), net.chains.size()) << "a chain is repeated";
}

}  // namespace

TEST(NetCompletion, VoronoiOfOctahedronVerticesOnSphere) {
  SurfaceMesh s = mesh_of(sphere_data(3));
  std::vector<Vertex> f;
  for (int i = 0; i < 6; ++i) f.push_back(Vertex(i));  // the octahedron's corners
  auto vd = features::geodesic_voronoi(s, f);
  EXPECT_EQ(vd.adjacent.size(), 12u);  // the octahedron's edges
  for (const auto& pr : vd.adjacent) EXPECT_FALSE(pr[0] == 0 && pr[1] == 1) << "+x and -x are not neighbours";
}

TEST(NetCompletion, TooFewFeaturesIsAClearError) {
  SurfaceMesh s = mesh_of(sphere_data(2));
  try {
    features::complete_net(s, {Vertex(0), Vertex(1)}, s, {Vertex(0), Vertex(1)}, 0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFeatures);
    EXPECT_NE(std::string(e.what()).find("at least 3"), std::string::npos);
  }
}

TEST(NetCompletion, FeaturesPackedOnOneSideOfATorusAreRefused) {
  auto t = io::load_mesh_file(shared_data("genus1/small/torus_16x8.obj")).mesh;
  // eight features around one vertex: their Voronoi regions cannot cut the handle
  std::vector<Vertex> f{Vertex(0)};
  for (Vertex w : t.neighbors(Vertex(0))) f.push_back(w);
  for (Vertex w : t.neighbors(f[1]))
    if (std::find(f.begin(), f.end(), w) == f.end() && f.size() < 8) f.push_back(w);
  try {
    features::complete_net(t, f, t, f, 1);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFeatures);
    EXPECT_NE(std::string(e.what()).find("handle"), std::string::npos) << e.what();
  }
}

TEST(NetCompletion, TorusNeedsSevenFeatures) {
  auto t = io::load_mesh_file(shared_data("genus1/small/torus_16x8.obj")).mesh;
  std::vector<Vertex> f{Vertex(0), Vertex(20), Vertex(40), Vertex(60), Vertex(80), Vertex(100)};
  EXPECT_THROW(features::complete_net(t, f, t, f, 1), Error);
}

class CompletionOnPairs : public ::testing::TestWithParam<std::tuple<std::string, std::string, int>> {};

TEST_P(CompletionOnPairs, GivesAClosedTriangulation) {
  const auto& [fa, fb, n] = GetParam();
  auto a = io::load_mesh_file(shared_data(fa)).mesh;
  auto b = io::load_mesh_file(shared_data(fb)).mesh;
  const int genus = fa.rfind("genus1", 0) == 0 ? 1 : 0;
  Picked p = farthest_points(a, b, n);
  auto net = features::complete_net(a, p.a, b, p.b, genus);
  expect_triangulation(net, n, genus);
  for (bool added : net.added) EXPECT_TRUE(added);
}

INSTANTIATE_TEST_SUITE_P(
    Genus0, CompletionOnPairs,
    ::testing::Combine(::testing::Values("genus0/small/spot_dec600.obj", "genus0/medium/spot_triangulated.obj",
                                         "genus0/medium/penguin.obj"),
                       ::testing::Values("genus0/small/blub_dec600.obj", "genus0/medium/bunny.obj"),
                       ::testing::Values(4, 6, 10, 20)));
INSTANTIATE_TEST_SUITE_P(
    Genus1, CompletionOnPairs,
    ::testing::Combine(::testing::Values("genus1/small/torus_16x8.obj"),
                       ::testing::Values("genus1/small/bob_dec600.obj", "genus1/medium/bob_tri.obj",
                                         "genus1/small/torus_24x12_thin.obj"),
                       ::testing::Values(20, 30, 40)));

#include "polymorph/decompose/decompose.h"

namespace {
/// Every face in one patch, every patch a disk bordered by chains, same cycles on both meshes.
void expect_valid_decomposition(const Decomposition& d) {
  ASSERT_FALSE(d.patches.empty());
  EXPECT_EQ(d.face_patch_a.size(), d.mesh_a.n_faces());
  EXPECT_EQ(d.face_patch_b.size(), d.mesh_b.n_faces());
  size_t fa = 0, fb = 0;
  for (const Patch& p : d.patches) {
    EXPECT_GE(p.sides.size(), 3u) << "completed nets are triangulations";
    EXPECT_FALSE(p.faces_a.empty());
    EXPECT_FALSE(p.faces_b.empty());
    fa += p.faces_a.size();
    fb += p.faces_b.size();
  }
  EXPECT_EQ(fa, d.mesh_a.n_faces());
  EXPECT_EQ(fb, d.mesh_b.n_faces());
  for (int f : d.face_patch_a) EXPECT_GE(f, 0);
  for (int f : d.face_patch_b) EXPECT_GE(f, 0);
}
}  // namespace

namespace {
/// The picked pairs as a feature file's features, by 3D point or by vertex id.
FeatureSpec spec_of(const Picked& p, const SurfaceMesh& a, const SurfaceMesh& b, bool by_point) {
  FeatureSpec spec;
  for (size_t i = 0; i < p.a.size(); ++i) {
    FeaturePair fp;
    if (by_point) {
      fp.a.point = a.position(p.a[i]);
      fp.b.point = b.position(p.b[i]);
    } else {
      fp.a.vertex = p.a[i].idx();
      fp.b.vertex = p.b[i].idx();
    }
    spec.features.push_back(fp);
  }
  return spec;
}
}  // namespace

class CompletedDecomposition : public ::testing::TestWithParam<std::tuple<std::string, std::string, int>> {};

TEST_P(CompletedDecomposition, RoutesToDiskPatchesOnBoth) {
  const auto& [fa, fb, n] = GetParam();
  auto a = io::load_mesh_file(shared_data(fa)).mesh;
  auto b = io::load_mesh_file(shared_data(fb)).mesh;
  Picked p = farthest_points(a, b, n);
  FeatureSpec spec = spec_of(p, a, b, /*by_point=*/true);
  spec.options.complete_net = true;
  Decomposition d = decompose(a, b, spec);
  expect_valid_decomposition(d);
  const int genus = fa.rfind("genus1", 0) == 0 ? 1 : 0;
  EXPECT_EQ(static_cast<int>(d.patches.size()), genus == 0 ? 2 * n - 4 : 2 * n);
  for (const Chain& c : d.chains) EXPECT_TRUE(c.added);
}

INSTANTIATE_TEST_SUITE_P(Genus0, CompletedDecomposition,
                         ::testing::Combine(::testing::Values("genus0/small/spot_dec300.obj", "genus0/medium/spot_triangulated.obj"),
                                            ::testing::Values("genus0/small/blub_dec300.obj", "genus0/medium/bunny.obj"),
                                            ::testing::Values(4, 6, 10, 20)));
// Genus 1: torus <-> thin torus of another resolution. (torus <-> bob with features mapped by
// bounding box is not handle-consistent: completion then refuses with a clear error.)
INSTANTIATE_TEST_SUITE_P(Genus1, CompletedDecomposition,
                         ::testing::Combine(::testing::Values("genus1/small/torus_16x8.obj"),
                                            ::testing::Values("genus1/small/torus_24x12_thin.obj"),
                                            ::testing::Values(20, 30)));

#include "net_cases.h"
#include "polymorph/features/feature_spec.h"

namespace {

struct Genus1Pair {
  const char* a;
  TorusFrame fa;
  const char* b;
  TorusFrame fb;
};

const Genus1Pair kGenus1Pairs[] = {
    {"genus1/small/torus_16x8.obj", {}, "genus1/small/torus_24x12_thin.obj", {}},
    {"genus1/small/torus_16x8.obj", {}, "genus1/small/bob_dec300.obj", {1, Vec3(0.15, 0, 0)}},
    {"genus1/small/torus_16x8.obj", {}, "genus1/small/bob_dec600.obj", {1, Vec3(0.15, 0, 0)}},
    {"genus1/small/torus_16x8.obj", {}, "genus1/medium/bob_tri.obj", {1, Vec3(0.15, 0, 0)}},
};

/// Feature count of random set `seed`: 8 to 20.
int census_count(unsigned seed) {
  const char* base = std::getenv("POLYMORPH_CENSUS_BASE");
  return (base ? std::atoi(base) : 8) + static_cast<int>(seed % 13);
}

}  // namespace

// Success counts of completion + routing on random feature sets (run with
// --gtest_also_run_disabled_tests --gtest_filter='*Census*'; POLYMORPH_CENSUS_SETS sets how many).
TEST(NetCompletion, DISABLED_Genus1Census) {
  const char* env = std::getenv("POLYMORPH_CENSUS_SETS");
  const unsigned sets = env ? static_cast<unsigned>(std::atoi(env)) : 30u;
  for (const auto& pr : kGenus1Pairs) {
    auto a = io::load_mesh_file(shared_data(pr.a)).mesh;
    auto b = io::load_mesh_file(shared_data(pr.b)).mesh;
    int ok = 0;
    for (unsigned s = 0; s < sets; ++s) {
      FeatureSpec spec = parse_features(random_torus_features(a, pr.fa, b, pr.fb, census_count(s), s));
      spec.options.complete_net = true;
      try {
        if (std::getenv("POLYMORPH_CENSUS_PIPELINE")) {
          const pipeline::MorphResult r = pipeline::run(a, b, spec);
          if (!r.invariants.ok()) {
            std::printf("  %s <-> %s set %u: merged mesh: %s\n", pr.a, pr.b, s, r.invariants.problem.c_str());
            continue;
          }
        } else {
          Decomposition d = decompose(a, b, spec);
          expect_valid_decomposition(d);
        }
        ++ok;
      } catch (const Error& e) {
        std::printf("  %s <-> %s set %u (%zu features): %s\n", pr.a, pr.b, s, spec.features.size(), e.what());
      }
    }
    std::printf("%s <-> %s: %d of %u\n", pr.a, pr.b, ok, sets);
  }
}


namespace {

/// Every patch is a disk on both meshes (one piece, Euler characteristic 1, one boundary loop),
/// and both meshes have the same patch graph: the face left of every side of a patch, on A and
/// on B, is in that patch.
void expect_same_disk_patches(const Decomposition& d) {
  for (int s = 0; s < 2; ++s) {
    const SurfaceMesh& m = s == 0 ? d.mesh_a : d.mesh_b;
    const std::vector<int>& fp = s == 0 ? d.face_patch_a : d.face_patch_b;
    for (size_t p = 0; p < d.patches.size(); ++p) {
      const auto& faces = s == 0 ? d.patches[p].faces_a : d.patches[p].faces_b;
      std::set<int> vs, es;
      std::map<int, int> next;  // boundary halfedge chain: from vertex -> to vertex
      for (Face f : faces)
        for (Halfedge h : m.halfedges(f)) {
          vs.insert(m.to_vertex(h).idx());
          es.insert(SurfaceMesh::edge(h).idx());
          const Face o = m.face(SurfaceMesh::opposite(h));
          if (!o.is_valid() || fp[static_cast<size_t>(o.idx())] != static_cast<int>(p)) next[m.from_vertex(h).idx()] = m.to_vertex(h).idx();
        }
      const long chi = static_cast<long>(vs.size()) - static_cast<long>(es.size()) + static_cast<long>(faces.size());
      EXPECT_EQ(chi, 1) << "patch " << p << " on mesh " << "AB"[s];
      ASSERT_FALSE(next.empty());
      size_t loop = 0;
      int v = next.begin()->first;
      do {
        v = next.count(v) ? next[v] : -1;
        ++loop;
      } while (v != next.begin()->first && v >= 0 && loop <= next.size());
      EXPECT_EQ(loop, next.size()) << "patch " << p << " on mesh " << "AB"[s] << " has more than one boundary loop";
      for (const PatchSide& side : d.patches[p].sides) {
        const Chain& c = d.chains[static_cast<size_t>(side.chain)];
        std::vector<Vertex> path = s == 0 ? c.path_a : c.path_b;
        if (side.reversed) std::reverse(path.begin(), path.end());
        for (size_t k = 0; k + 1 < path.size(); ++k)
          ASSERT_EQ(fp[static_cast<size_t>(m.face(m.find_halfedge(path[k], path[k + 1])).idx())], static_cast<int>(p))
              << "chain " << side.chain << " does not border patch " << p << " on mesh " << "AB"[s];
      }
    }
  }
}


struct Genus1Case {
  int pair;  // index into kGenus1Pairs
  int features;
  unsigned seed;
};

std::ostream& operator<<(std::ostream& os, const Genus1Case& c) {
  return os << kGenus1Pairs[c.pair].b << " with " << c.features << " random features (seed " << c.seed << ")";
}

}  // namespace

class CompletedTorusMorph : public ::testing::TestWithParam<Genus1Case> {};

// Random corresponding features (by angle round the hole and round the tube), net completed by
// cutting the handle first, then the whole pipeline: valid decomposition, merged invariants.
TEST_P(CompletedTorusMorph, CutsTheHandleAlikeAndMergesCleanly) {
  const Genus1Case c = GetParam();
  const Genus1Pair& pr = kGenus1Pairs[c.pair];
  auto a = io::load_mesh_file(shared_data(pr.a)).mesh;
  auto b = io::load_mesh_file(shared_data(pr.b)).mesh;
  FeatureSpec spec = parse_features(random_torus_features(a, pr.fa, b, pr.fb, c.features, c.seed));
  ASSERT_EQ(static_cast<int>(spec.features.size()), c.features);
  spec.options.complete_net = true;
  const pipeline::MorphResult r = pipeline::run(a, b, spec);
  const Decomposition& d = r.decomposition;
  EXPECT_EQ(d.genus, 1);
  expect_valid_decomposition(d);
  expect_same_disk_patches(d);
  EXPECT_EQ(static_cast<int>(d.patches.size()), 2 * c.features);  // a triangulated torus: F = 2V
  EXPECT_EQ(static_cast<int>(d.chains.size()), 3 * c.features);
  for (const Chain& ch : d.chains) EXPECT_TRUE(ch.added);
  expect_merged_invariants(r, 1);
}

INSTANTIATE_TEST_SUITE_P(Genus1, CompletedTorusMorph,
                         ::testing::Values(Genus1Case{0, 12, 100}, Genus1Case{0, 16, 101}, Genus1Case{0, 20, 102},
                                           Genus1Case{1, 12, 100}, Genus1Case{1, 16, 101}, Genus1Case{1, 20, 102},
                                           Genus1Case{2, 12, 100}, Genus1Case{2, 16, 101}, Genus1Case{2, 20, 102},
                                           Genus1Case{3, 16, 101}));  // bob_tri (10k faces): one case, for the asan run

class CompletedSphereMorph : public ::testing::TestWithParam<std::tuple<std::string, std::string, int>> {};

// Genus-0 real pairs: features by farthest-point sampling, completed net, whole pipeline.
TEST_P(CompletedSphereMorph, MergesCleanly) {
  const auto& [fa, fb, n] = GetParam();
  auto a = io::load_mesh_file(shared_data(fa)).mesh;
  auto b = io::load_mesh_file(shared_data(fb)).mesh;
  Picked p = farthest_points(a, b, n);
  FeatureSpec spec = spec_of(p, a, b, /*by_point=*/false);
  spec.options.complete_net = true;
  const pipeline::MorphResult r = pipeline::run(a, b, spec);
  expect_valid_decomposition(r.decomposition);
  expect_same_disk_patches(r.decomposition);
  EXPECT_EQ(static_cast<int>(r.decomposition.patches.size()), 2 * n - 4);
  expect_merged_invariants(r, 0);
}

INSTANTIATE_TEST_SUITE_P(
    Genus0, CompletedSphereMorph,
    ::testing::Values(std::make_tuple("genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj", 4),
                      std::make_tuple("genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj", 6),
                      std::make_tuple("genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj", 10),
                      std::make_tuple("genus0/small/spot_dec300.obj", "genus0/small/blub_dec300.obj", 20),
                      std::make_tuple("genus0/small/spot_dec600.obj", "genus0/small/blub_dec600.obj", 10),
                      std::make_tuple("genus0/small/spot_low_resolution.obj", "genus0/small/fish_low_resolution.obj", 10)));
// (medium genus-0 pairs are completed and decomposed in CompletedDecomposition; through the whole
// pipeline they take a minute each under asan)

// Features that do not go round the handle: the completion refuses with an error that says what
// it tried, and never hands on a broken decomposition.
TEST(NetCompletion, TorusFeaturesOnOneSideGiveAClearError) {
  auto a = io::load_mesh_file(shared_data("genus1/small/torus_16x8.obj")).mesh;
  auto b = io::load_mesh_file(shared_data("genus1/small/bob_dec300.obj")).mesh;
  const auto uva = torus_angles(a, 2, Vec3::Zero()), uvb = torus_angles(b, 1, Vec3(0.15, 0, 0));
  FeatureSpec spec;
  for (int i = 0; i < 9; ++i) {  // a 3 x 3 patch of angles on the outside of the tube
    const double u = 0.25 * (i / 3), v = 0.3 * (i % 3);
    FeaturePair fp;
    fp.a.vertex = torus_vertex_at(uva, u, v);
    fp.b.vertex = torus_vertex_at(uvb, u, v);
    spec.features.push_back(fp);
  }
  spec.options.complete_net = true;
  try {
    decompose(a, b, spec);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ErrorCode::kInvalidFeatures) << e.what();
    const std::string msg = e.what();
    EXPECT_NE(msg.find("cutting the handle first failed"), std::string::npos) << msg;
    EXPECT_NE(msg.find("handle"), std::string::npos) << msg;
  }
}

TEST(NetCompletion, TorusCocycleMeasuresHomology) {
  auto t = io::load_mesh_file(shared_data("genus1/small/torus_16x8.obj")).mesh;
  const auto w = features::torus_cocycle(t);
  // every face sums to zero
  for (size_t f = 0; f < t.n_faces(); ++f) {
    std::array<int, 2> s{0, 0};
    for (Halfedge h : t.halfedges(Face(static_cast<int>(f)))) {
      const auto& x = w[static_cast<size_t>(SurfaceMesh::edge(h).idx())];
      const int sign = (h.idx() & 1) ? -1 : 1;
      s[0] += sign * x[0];
      s[1] += sign * x[1];
    }
    EXPECT_EQ(s, (std::array<int, 2>{0, 0})) << "face " << f;
  }
  // a loop round the tube and one round the hole have independent primitive classes
  const auto uv = torus_angles(t, 2, Vec3::Zero());
  auto loop_class = [&](bool round_tube) {
    std::vector<Vertex> loop;
    for (int k = 0; k < 32; ++k) {
      const double s = -M_PI + 2 * M_PI * k / 32;
      const Vertex v(round_tube ? torus_vertex_at(uv, 0.1, s) : torus_vertex_at(uv, s, 0.1));
      if (loop.empty() || loop.back() != v) loop.push_back(v);
    }
    if (loop.front() == loop.back()) loop.pop_back();
    std::array<int, 2> c{0, 0};
    for (size_t k = 0; k < loop.size(); ++k) {
      const Halfedge h = t.find_halfedge(loop[k], loop[(k + 1) % loop.size()]);
      EXPECT_TRUE(h.is_valid()) << "the sampled loop is not an edge path";
      if (!h.is_valid()) return c;
      const auto& x = w[static_cast<size_t>(SurfaceMesh::edge(h).idx())];
      const int sign = (h.idx() & 1) ? -1 : 1;
      c[0] += sign * x[0];
      c[1] += sign * x[1];
    }
    return c;
  };
  const auto m = loop_class(true), l = loop_class(false);
  EXPECT_EQ(std::abs(m[0] * l[1] - m[1] * l[0]), 1) << m[0] << "," << m[1] << " / " << l[0] << "," << l[1];
}
