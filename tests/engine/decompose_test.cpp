// Decomposition of two meshes into corresponding disk patches, on procedural and real pairs.

#include <gtest/gtest.h>

#include <cstdlib>
#include <map>
#include <set>

#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/decompose/net_session.h"
#include "polymorph/features/routing.h"
#include "polymorph/io/load.h"

using namespace polymorph;
using nlohmann::json;

namespace {

/// Every face in exactly one patch, each patch a disk bounded CCW by its chain cycle, the same
/// cycle on both meshes, chains disjoint except at features.
void expect_valid(const Decomposition& d, size_t n_patches) {
  ASSERT_EQ(d.patches.size(), n_patches);
  for (int side = 0; side < 2; ++side) {
    const SurfaceMesh& m = side ? d.mesh_b : d.mesh_a;
    const auto& fp = side ? d.face_patch_b : d.face_patch_a;
    ASSERT_EQ(fp.size(), m.n_faces());
    std::vector<int> count(m.n_faces(), 0);
    for (size_t p = 0; p < d.patches.size(); ++p) {
      const auto& faces = side ? d.patches[p].faces_b : d.patches[p].faces_a;
      EXPECT_FALSE(faces.empty()) << "patch " << p;
      for (Face f : faces) {
        ++count[static_cast<size_t>(f.idx())];
        EXPECT_EQ(fp[static_cast<size_t>(f.idx())], static_cast<int>(p));
      }
      // Disk: V - E + F = 1 over the closed patch.
      std::vector<char> vs(m.n_vertices(), 0), es(m.n_edges(), 0);
      long V = 0, E = 0;
      for (Face f : faces)
        for (Halfedge h : m.halfedges(f)) {
          if (!vs[static_cast<size_t>(m.to_vertex(h).idx())]++) ++V;
          if (!es[static_cast<size_t>(SurfaceMesh::edge(h).idx())]++) ++E;
        }
      EXPECT_EQ(V - E + static_cast<long>(faces.size()), 1) << "patch " << p << " on mesh " << side;
      // Boundary: the chain cycle, CCW with the patch on the left, closed at features.
      const auto& sides = d.patches[p].sides;
      for (size_t k = 0; k < sides.size(); ++k) {
        const Chain& c = d.chains[static_cast<size_t>(sides[k].chain)];
        std::vector<Vertex> path = side ? c.path_b : c.path_a;
        if (sides[k].reversed) std::reverse(path.begin(), path.end());
        for (size_t i = 0; i + 1 < path.size(); ++i) {
          const Halfedge h = m.find_halfedge(path[i], path[i + 1]);
          ASSERT_TRUE(h.is_valid());
          EXPECT_EQ(fp[static_cast<size_t>(m.face(h).idx())], static_cast<int>(p)) << "patch not on the left of its boundary";
          EXPECT_NE(fp[static_cast<size_t>(m.face(SurfaceMesh::opposite(h)).idx())], static_cast<int>(p));
        }
        const Chain& next = d.chains[static_cast<size_t>(sides[(k + 1) % sides.size()].chain)];
        const int end = sides[k].reversed ? c.from : c.to;
        const int start = sides[(k + 1) % sides.size()].reversed ? next.to : next.from;
        EXPECT_EQ(end, start) << "patch " << p << " cycle is not closed";
      }
    }
    for (size_t f = 0; f < count.size(); ++f) ASSERT_EQ(count[f], 1) << "face " << f << " on mesh " << side;
    // Chains meet only at features.
    std::vector<int> owner(m.n_vertices(), -1);
    for (size_t c = 0; c < d.chains.size(); ++c) {
      const auto& path = side ? d.chains[c].path_b : d.chains[c].path_a;
      EXPECT_EQ(path.front(), (side ? d.feature_b : d.feature_a)[static_cast<size_t>(d.chains[c].from)]);
      EXPECT_EQ(path.back(), (side ? d.feature_b : d.feature_a)[static_cast<size_t>(d.chains[c].to)]);
      for (size_t i = 1; i + 1 < path.size(); ++i) {
        EXPECT_EQ(owner[static_cast<size_t>(path[i].idx())], -1);
        owner[static_cast<size_t>(path[i].idx())] = static_cast<int>(c);
      }
    }
    m.check_integrity();
  }
}

SurfaceMesh load(const std::string& rel) { return io::load_mesh_file(test::shared_data(rel)).mesh; }

ErrorCode code_of(const std::function<void()>& f, std::string* msg = nullptr) {
  try {
    f();
  } catch (const Error& e) {
    if (msg) *msg = e.what();
    return e.code();
  }
  return ErrorCode::kInternal;
}

}  // namespace

TEST(Decompose, OctahedronToSphere) {
  const SurfaceMesh a = test::mesh_of(test::octahedron_data());
  const SurfaceMesh b = test::mesh_of(test::sphere_data(3));
  for (const char* routing : {"consistent", "sequential"}) {
    json j = test::octahedral_net(a, b);
    j["options"]["routing"] = routing;
    const Decomposition d = decompose(a, b, parse_features(j));
    expect_valid(d, 8);
    for (const Patch& p : d.patches) {
      EXPECT_EQ(p.sides.size(), 3u);
      EXPECT_EQ(p.faces_b.size(), d.mesh_b.n_faces() / 8) << routing;
    }
    EXPECT_TRUE(d.warnings.empty());
  }
}

TEST(Decompose, RealOctahedralNetsSpotBlub) {
  const SurfaceMesh a = load("genus0/small/spot_dec300.obj"), b = load("genus0/small/blub_dec300.obj");
  const Decomposition d = decompose(a, b, parse_features(test::octahedral_net(a, b)));
  expect_valid(d, 8);
  for (size_t f = 0; f < d.rotation.size(); ++f) EXPECT_EQ(d.rotation[f].size(), 4u);
}

// Routing splits only the chords (edges outside the net between two net vertices) that a
// chain's path runs through: on the real pairs, every vertex it added lies on a chain, except
// the midpoints of input edges joining two features (split before routing), and the input
// face counts are kept for the size ratio. Straightening splits nothing of its own.
TEST(Decompose, RoutingRefinesOnlyOnChainPaths) {
  for (const auto& [fa, fb] : test::kRealOctahedralPairs) {
    SCOPED_TRACE(fa + " <-> " + fb);
    const SurfaceMesh a = load(fa), b = load(fb);
    FeatureSpec spec = parse_features(test::octahedral_net(a, b));
    spec.options.straighten = false;
    const Decomposition routed = decompose(a, b, spec);
    spec.options.straighten = true;
    const Decomposition straightened = decompose(a, b, spec);
    for (const Decomposition* d : {&routed, &straightened}) {
      expect_valid(*d, 8);
      EXPECT_EQ(d->input_faces_a, a.n_faces());
      EXPECT_EQ(d->input_faces_b, b.n_faces());
      for (int side = 0; side < 2; ++side) {
        const SurfaceMesh& in = side ? b : a;
        const SurfaceMesh& out = side ? d->mesh_b : d->mesh_a;
        const auto& feats = side ? d->feature_b : d->feature_a;
        std::vector<char> on_chain(out.n_vertices(), 0);
        for (const Chain& c : d->chains)
          for (Vertex v : side ? c.path_b : c.path_a) on_chain[static_cast<size_t>(v.idx())] = 1;
        std::set<int> feature_set;
        for (Vertex f : feats) feature_set.insert(f.idx());
        size_t feature_edges = 0;  // input edges between two features
        for (size_t e = 0; e < in.n_edges(); ++e) {
          const Halfedge h = SurfaceMesh::halfedge(Edge(static_cast<int>(e)), 0);
          feature_edges += feature_set.count(in.to_vertex(h).idx()) && feature_set.count(in.from_vertex(h).idx());
        }
        size_t off_chain = 0;
        for (size_t v = in.n_vertices(); v < out.n_vertices(); ++v) off_chain += on_chain[v] ? 0 : 1;
        // Straightening splits nothing off its new paths; what routing split on a path that
        // straightening then left stays behind.
        const size_t left_behind = d == &straightened ? (side ? routed.added_vertices_b : routed.added_vertices_a) : 0;
        EXPECT_LE(off_chain, feature_edges + left_behind) << (side ? "B" : "A") << ": vertices added off the chains";
        EXPECT_EQ(out.n_vertices() - in.n_vertices(), side ? d->added_vertices_b : d->added_vertices_a);
      }
    }
  }
}

namespace {

/// Faces of `m` with all three corners on chains of the net and none a feature: a chain running
/// next to another one.
size_t corridor_faces(const Decomposition& d, bool b_side) {
  const SurfaceMesh& m = b_side ? d.mesh_b : d.mesh_a;
  std::vector<char> mark(m.n_vertices(), 0);
  for (const Chain& c : d.chains)
    for (Vertex v : b_side ? c.path_b : c.path_a) mark[static_cast<size_t>(v.idx())] = 1;
  for (Vertex f : b_side ? d.feature_b : d.feature_a) mark[static_cast<size_t>(f.idx())] = 2;
  size_t n = 0;
  for (size_t f = 0; f < m.n_faces(); ++f) {
    bool corridor = true;
    for (Vertex v : m.vertices(Face(static_cast<int>(f)))) corridor = corridor && mark[static_cast<size_t>(v.idx())] == 1;
    n += corridor ? 1 : 0;
  }
  return n;
}

}  // namespace

// Straightening keeps chains off their neighbours: where the shortest path runs next to
// another chain (faces with all corners on the net), the chain is re-routed along the straight
// line of its corridor's map. Fewer such faces on every real pair than with the shortest paths
// alone (straighten off, which is what straightening by shortest path gave too).
TEST(Decompose, StraighteningKeepsChainsApart) {
  size_t straight = 0, shortest = 0;
  for (const auto& [fa, fb] : test::kRealOctahedralPairs) {
    SCOPED_TRACE(fa + " <-> " + fb);
    const SurfaceMesh a = load(fa), b = load(fb);
    FeatureSpec spec = parse_features(test::octahedral_net(a, b));
    const Decomposition d = decompose(a, b, spec);
    spec.options.straighten = false;
    const Decomposition d0 = decompose(a, b, spec);
    spec.options.straighten = true;
    spec.options.threads = 1;  // the same net when A and B are straightened one after the other
    const Decomposition d1 = decompose(a, b, spec);
    ASSERT_EQ(d1.chains.size(), d.chains.size());
    for (size_t c = 0; c < d.chains.size(); ++c) {
      EXPECT_EQ(d1.chains[c].path_a, d.chains[c].path_a) << "chain " << c;
      EXPECT_EQ(d1.chains[c].path_b, d.chains[c].path_b) << "chain " << c;
    }
    const size_t s = corridor_faces(d, false) + corridor_faces(d, true);
    const size_t s0 = corridor_faces(d0, false) + corridor_faces(d0, true);
    std::cout << fa << " <-> " << fb << ": corridor faces " << s << " (straighten off " << s0 << ")\n";
    EXPECT_LE(s, s0);
    straight += s;
    shortest += s0;
  }
  EXPECT_LT(4 * straight, 3 * shortest);  // measured: 829 vs 1230
}

TEST(Decompose, SummaryJson) {
  const SurfaceMesh a = test::mesh_of(test::octahedron_data());
  const SurfaceMesh b = test::mesh_of(test::sphere_data(2));
  const Decomposition d = decompose(a, b, parse_features(test::octahedral_net(a, b)));
  const json s = summary_json(d);
  ASSERT_EQ(s["patches"].size(), 8u);
  EXPECT_EQ(s["face_patch_a"].size(), d.mesh_a.n_faces());
  EXPECT_EQ(s["face_patch_b"].size(), d.mesh_b.n_faces());
  size_t total = 0;
  for (const auto& p : s["patches"]) total += p["faces_b"].get<size_t>();
  EXPECT_EQ(total, d.mesh_b.n_faces());
}

TEST(Decompose, FeatureOnOneChainIsRejected) {
  const SurfaceMesh a = test::mesh_of(test::sphere_data(2));
  json j = json::parse(R"({"features": [{"a": 0, "b": 0}, {"a": 2, "b": 2}, {"a": 4, "b": 4}, {"a": 1, "b": 1}],
                           "loops": [[0, 1, 2]], "chains": [[0, 3]]})");
  std::string msg;
  EXPECT_EQ(code_of([&] { decompose(a, a, parse_features(j)); }, &msg), ErrorCode::kInvalidFeatures);
  EXPECT_NE(msg.find("feature 3 ends only one chain (chains[0])"), std::string::npos) << msg;
}

TEST(Decompose, RealOctahedralNets) {
  const std::pair<const char*, const char*> pairs[] = {
      {"genus0/medium/spot_triangulated.obj", "genus0/medium/blub_triangulated.obj"},
      {"genus0/medium/spot_remeshed.obj", "genus0/medium/fish_remeshed.obj"},
      {"genus0/medium/penguin.obj", "genus0/medium/bunny.obj"},
      {"genus0/medium/spot_remeshed.obj", "genus0/medium/armadillo.obj"}};
  for (const auto& [pa, pb] : pairs) {
    SCOPED_TRACE(std::string(pa) + " <-> " + pb);
    const SurfaceMesh a = load(pa), b = load(pb);
    const Decomposition d = decompose(a, b, parse_features(test::octahedral_net(a, b)));
    expect_valid(d, 8);
    for (const Patch& p : d.patches) EXPECT_EQ(p.sides.size(), 3u);
    // No mirror warning; bounding-box extremes of unrelated shapes may leave patches of
    // different sizes (the patch-area warning, tested below).
    for (const std::string& w : d.warnings) EXPECT_EQ(w.find("mirror-wise"), std::string::npos) << w;
  }
}

TEST(Decompose, DenseBlobNets) {
  const SurfaceMesh a = test::mesh_of(test::blob_data(25, 1));   // 5000 triangles
  const SurfaceMesh b = test::mesh_of(test::blob_data(46, 2));   // 16928 triangles
  const json net = test::dense_net(a, b, 45);
  ASSERT_EQ(net["chains"].size(), 129u);
  const Decomposition d = decompose(a, b, parse_features(net));
  expect_valid(d, 86);
  for (const Patch& p : d.patches) EXPECT_EQ(p.sides.size(), 3u);
}

TEST(Decompose, CubeNetToSphere) {
  // Cube corners as features, its 12 edges as chains: 6 quadrilateral patches.
  const SurfaceMesh a = load("genus0/small/cube.obj");
  const SurfaceMesh b = test::mesh_of(test::sphere_data(3));
  json j;
  const int corner[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1}, {-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1}};
  Vec3 lo = a.positions()[0], hi = lo;
  for (const Vec3& p : a.positions()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  for (const auto& c : corner) {
    const Vec3 pa = 0.5 * (lo + hi) + 0.5 * Vec3(c[0], c[1], c[2]).cwiseProduct(hi - lo);
    const Vec3 pb = Vec3(c[0], c[1], c[2]).normalized();
    j["features"].push_back({{"a", {pa.x(), pa.y(), pa.z()}}, {"b", {pb.x(), pb.y(), pb.z()}}});
  }
  j["loops"] = json::parse("[[0, 1, 2, 3], [4, 5, 6, 7]]");
  j["chains"] = json::parse("[[0, 4], [1, 5], [2, 6], [3, 7]]");
  const Decomposition d = decompose(a, b, parse_features(j));
  expect_valid(d, 6);
  for (const Patch& p : d.patches) EXPECT_EQ(p.sides.size(), 4u);
}

// A net whose patches cover very different shares of A and B gets one warning naming the worst
// patch, its corner features and both shares; the patch it names really differs that much.
TEST(Decompose, PatchAreaWarningNamesTheMismatchedPatch) {
  const SurfaceMesh a = load("genus0/small/spot_low_resolution.obj"), b = load("genus0/small/fish_low_resolution.obj");
  const Decomposition d = decompose(a, b, parse_features(test::octahedral_net(a, b)));
  ASSERT_EQ(d.warnings.size(), 1u);
  const std::string& w = d.warnings[0];
  EXPECT_NE(w.find("% of A and "), std::string::npos) << w;
  const size_t at = w.find(": patch ");
  ASSERT_NE(at, std::string::npos) << w;
  const size_t p = std::stoul(w.substr(at + 8));
  ASSERT_LT(p, d.patches.size());
  auto share = [&](const SurfaceMesh& m, const std::vector<Face>& faces) {
    double s = 0;
    for (Face f : faces) s += m.face_area(f);
    return s / m.surface_area();
  };
  const double sa = share(d.mesh_a, d.patches[p].faces_a), sb = share(d.mesh_b, d.patches[p].faces_b);
  EXPECT_GT(std::max(sa / sb, sb / sa), 4.0) << w;
  // The same check finds nothing on a decomposition of a mesh with itself.
  const Decomposition self = decompose(a, a, parse_features(test::octahedral_net(a, a)));
  EXPECT_TRUE(patch_area_warnings(self).empty());
  EXPECT_TRUE(self.warnings.empty());
}

TEST(Decompose, MirroredFeaturesWarnOrFailSequential) {
  const SurfaceMesh a = test::mesh_of(test::sphere_data(2));
  const SurfaceMesh b = test::mesh_of(test::sphere_data(3));
  json j = test::octahedral_net(a, b);
  std::swap(j["features"][2]["b"], j["features"][3]["b"]);  // +y and -y swapped on B: a mirror image
  const Decomposition d = decompose(a, b, parse_features(j));
  expect_valid(d, 8);
  ASSERT_EQ(d.warnings.size(), 1u);
  EXPECT_NE(d.warnings[0].find("mirror-wise"), std::string::npos) << d.warnings[0];
  j["options"]["routing"] = "sequential";
  std::string msg;
  EXPECT_EQ(code_of([&] { decompose(a, b, parse_features(j)); }, &msg), ErrorCode::kInconsistentNet);
  EXPECT_NE(msg.find("different counter-clockwise order on A ("), std::string::npos) << msg;
  EXPECT_NE(msg.find(") and on B ("), std::string::npos) << msg;
  EXPECT_EQ(msg.rfind("feature ", 0), 0u) << msg;
}

TEST(Decompose, BadNetsGivePreciseErrors) {
  const SurfaceMesh s = test::mesh_of(test::sphere_data(3));
  // Two separate loops (north and south): the band between them has a hole.
  auto near = [&](double x, double y, double z) { return json::array({x, y, z}); };
  json two;
  const double r = std::sqrt(0.5);
  for (double z : {r, -r})
    for (int k = 0; k < 3; ++k) {
      const double t = 2 * M_PI * k / 3;
      two["features"].push_back({{"a", near(r * std::cos(t), r * std::sin(t), z)}, {"b", near(r * std::cos(t), r * std::sin(t), z)}});
    }
  two["loops"] = json::parse("[[0, 1, 2], [3, 4, 5]]");
  std::string msg;
  EXPECT_EQ(code_of([&] { decompose(s, s, parse_features(two)); }, &msg), ErrorCode::kPatchNotDisk);
  EXPECT_NE(msg.find("2 boundary cycles (a hole)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not connected"), std::string::npos) << msg;
  // An equator loop drawn first, then chains from the north pole and the south pole to it and
  // between the poles. Sequential routing closes the loop before the pole-to-pole chain and
  // cannot route it even after refinement; consistent routing follows the planar embedding
  // (the loop winds so that both poles are on one side) and succeeds.
  json cut;
  for (int k = 0; k < 4; ++k) cut["features"].push_back({{"a", near(std::cos(k * M_PI / 2), std::sin(k * M_PI / 2), 0)},
                                                         {"b", near(std::cos(k * M_PI / 2), std::sin(k * M_PI / 2), 0)}});
  cut["features"].push_back({{"a", near(0, 0, 1)}, {"b", near(0, 0, 1)}});
  cut["features"].push_back({{"a", near(0, 0, -1)}, {"b", near(0, 0, -1)}});
  cut["chains"] = json::parse("[[0, 1], [1, 2], [2, 3], [3, 0], [4, 0], [5, 2], [4, 5]]");
  cut["options"]["routing"] = "sequential";
  EXPECT_EQ(code_of([&] { decompose(s, s, parse_features(cut)); }, &msg), ErrorCode::kRoutingFailed) << msg;
  EXPECT_NE(msg.find("chain 6 (chains[6], features 4-5) cannot be routed on mesh A"), std::string::npos) << msg;
  cut["options"]["routing"] = "consistent";
  expect_valid(decompose(s, s, parse_features(cut)), 3);
  // K5 cannot be drawn on a sphere.
  json k5;
  for (int k = 0; k < 5; ++k) k5["features"].push_back({{"a", k}, {"b", k}});
  k5["loops"] = json::parse("[[0, 1, 2, 3, 4]]");
  k5["chains"] = json::parse("[[0, 2], [0, 3], [1, 3], [1, 4], [2, 4]]");
  EXPECT_EQ(code_of([&] { decompose(s, s, parse_features(k5)); }, &msg), ErrorCode::kInconsistentNet);
  EXPECT_NE(msg.find("not planar"), std::string::npos) << msg;
  // Different genus.
  const SurfaceMesh t = test::mesh_of(test::torus_data(16, 8));
  EXPECT_EQ(code_of([&] { decompose(s, t, parse_features(k5)); }, &msg), ErrorCode::kNotHomeomorphic);
}

namespace {
json torus_grid(int nu_a, int nv_a, int nu_b, int nv_b) {
  json j;
  auto id = [](int i, int j, int nu, int nv) { return ((i * nu / 4) % nu) * nv + (j * nv / 4) % nv; };
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) j["features"].push_back({{"a", id(i, k, nu_a, nv_a)}, {"b", id(i, k, nu_b, nv_b)}});
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k) {
      j["chains"].push_back({i * 4 + k, ((i + 1) % 4) * 4 + k});
      j["chains"].push_back({i * 4 + k, i * 4 + (k + 1) % 4});
    }
  return j;
}
}  // namespace

TEST(Decompose, TorusGrid) {
  const SurfaceMesh a = test::mesh_of(test::torus_data(16, 8));
  const SurfaceMesh b = test::mesh_of(test::torus_data(24, 12));
  const Decomposition d = decompose(a, b, parse_features(torus_grid(16, 8, 24, 12)));
  EXPECT_EQ(d.genus, 1);
  expect_valid(d, 16);
  for (const Patch& p : d.patches) EXPECT_EQ(p.sides.size(), 4u);
}

TEST(Decompose, TorusNetThatDoesNotCutTheHandle) {
  const SurfaceMesh a = test::mesh_of(test::torus_data(16, 8));
  // A loop around the tube only: both sides are one annulus.
  json j;
  for (int k = 0; k < 4; ++k) j["features"].push_back({{"a", 2 * k}, {"b", 2 * k}});
  j["loops"] = json::parse("[[0, 1, 2, 3]]");
  std::string msg;
  EXPECT_EQ(code_of([&] { decompose(a, a, parse_features(j)); }, &msg), ErrorCode::kPatchNotDisk);
  EXPECT_NE(msg.find("a handle the net does not cut"), std::string::npos) << msg;
}

namespace {

/// Patch cycles as sequences of feature ids (each rotated to start at its smallest feature).
std::set<std::vector<int>> feature_cycles(const Decomposition& d) {
  std::set<std::vector<int>> out;
  for (const Patch& p : d.patches) {
    std::vector<int> cyc;
    for (const PatchSide& s : p.sides) {
      const Chain& c = d.chains[static_cast<size_t>(s.chain)];
      cyc.push_back(s.reversed ? c.to : c.from);
    }
    std::rotate(cyc.begin(), std::min_element(cyc.begin(), cyc.end()), cyc.end());
    out.insert(cyc);
  }
  return out;
}

/// Patches (by feature cycle) -> their faces on A and B.
std::map<std::vector<int>, std::pair<std::vector<Face>, std::vector<Face>>> patch_faces(const Decomposition& d) {
  std::map<std::vector<int>, std::pair<std::vector<Face>, std::vector<Face>>> out;
  const auto cycles = feature_cycles(d);
  for (const Patch& p : d.patches) {
    std::vector<int> cyc;
    for (const PatchSide& s : p.sides) {
      const Chain& c = d.chains[static_cast<size_t>(s.chain)];
      cyc.push_back(s.reversed ? c.to : c.from);
    }
    std::rotate(cyc.begin(), std::min_element(cyc.begin(), cyc.end()), cyc.end());
    out[cyc] = {p.faces_a, p.faces_b};
  }
  return out;
}

/// After an edit: valid, the same patch structure as a decomposition from scratch of the edited
/// net, and every patch that existed before with the same features kept exactly its faces.
void expect_edit_consistent(NetSession& s, const Decomposition& before, size_t n_patches, size_t untouched) {
  const Decomposition after = s.decomposition();
  expect_valid(after, n_patches);
  EXPECT_EQ(s.reused_patches(), untouched);
  const Decomposition scratch = decompose(after.mesh_a, after.mesh_b, s.current_spec());
  EXPECT_EQ(feature_cycles(after), feature_cycles(scratch));
  // Feature ids may shift when a feature is deleted: compare by the features' vertices on A and B.
  auto key = [](const Decomposition& d) {
    std::map<std::vector<int>, std::pair<std::vector<Face>, std::vector<Face>>> out;
    for (auto& [cyc, faces] : patch_faces(d)) {
      std::vector<int> vs;
      for (int f : cyc) {
        vs.push_back(d.feature_a[static_cast<size_t>(f)].idx());
        vs.push_back(d.feature_b[static_cast<size_t>(f)].idx());
      }
      out[vs] = faces;
    }
    return out;
  };
  const auto old_patches = key(before), new_patches = key(after);
  size_t same = 0;
  for (const auto& [cyc, faces] : new_patches) {
    auto it = old_patches.find(cyc);
    if (it == old_patches.end()) continue;
    EXPECT_EQ(it->second.first, faces.first) << "untouched patch changed on A";
    EXPECT_EQ(it->second.second, faces.second) << "untouched patch changed on B";
    ++same;
  }
  EXPECT_EQ(same, untouched);
}

}  // namespace

TEST(NetEdits, EachEditRecomputesOnlyTouchedPatches) {
  const SurfaceMesh a = load("genus0/small/spot_dec600.obj"), b = load("genus0/small/blub_dec600.obj");
  const FeatureSpec spec = parse_features(test::octahedral_net(a, b));
  NetSession s(a, b, spec, spec.options);
  s.route_all();
  Decomposition d = s.decomposition();
  expect_valid(d, 8);

  // Split chain 0 (+x to +y) at its middle vertex on A: the two patches beside it change.
  const auto& p0 = s.net_a().path(0);
  const int f6 = s.split_chain(0, 'a', p0[p0.size() / 2]);
  EXPECT_EQ(f6, 6);
  expect_edit_consistent(s, d, 8, 6);
  d = s.decomposition();

  // Add a chain from the new feature to -z across one of the two patches beside it: splits it.
  int target = -1;
  for (const Patch& p : d.patches)
    for (const PatchSide& side : p.sides)
      if (d.chains[static_cast<size_t>(side.chain)].from == 6 || d.chains[static_cast<size_t>(side.chain)].to == 6)
        for (const PatchSide& o : p.sides)
          for (int f : {d.chains[static_cast<size_t>(o.chain)].from, d.chains[static_cast<size_t>(o.chain)].to})
            if (f != 6 && f != 0 && f != 2) target = f;
  ASSERT_GE(target, 0);
  const int c = s.add_chain(6, target);
  expect_edit_consistent(s, d, 9, 7);
  d = s.decomposition();

  // Remove it again: the two halves merge.
  s.remove_chain(c);
  expect_edit_consistent(s, d, 8, 7);
  d = s.decomposition();

  // Move feature 6 on B to a free neighbour: only its two patches change.
  Vertex free_nb;
  for (Vertex w : s.net_b().mesh().neighbors(s.net_b().features()[6]))
    if (s.net_b().vertex_mark(w) == -1) free_nb = w;
  ASSERT_TRUE(free_nb.is_valid());
  s.move_feature(6, 'b', free_nb);
  EXPECT_EQ(s.net_b().features()[6], free_nb);
  expect_edit_consistent(s, d, 8, 6);
  d = s.decomposition();

  // Delete feature 6 with its chains would leave 0 and 2 joined only... it has 2 chains (to 0
  // and 2) and those keep 3 others each: allowed; the two patches beside it merge into one.
  s.delete_feature(6);
  expect_edit_consistent(s, d, 7, 6);

  // Bad edits are refused with a message and change nothing.
  std::string msg;
  EXPECT_EQ(code_of([&] { s.add_chain(0, 0); }, &msg), ErrorCode::kInvalidFeatures);
  EXPECT_EQ(code_of([&] { s.move_feature(0, 'a', s.net_a().path(3)[1]); }, &msg), ErrorCode::kInvalidFeatures);
  EXPECT_NE(msg.find("is on the net (chain 3)"), std::string::npos) << msg;
}

namespace {

/// A grid net on a genus-1 mesh: n x n features at angles (u, v) around the hole axis and
/// around the tube (right-handed about +axis), chains between grid neighbours: it cuts the
/// handle both ways.
std::vector<int> torus_grid_features(const SurfaceMesh& m, int axis, const Vec3& centre, int n) {
  const auto uv = test::torus_angles(m, axis, centre);
  std::vector<int> ids;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      ids.push_back(test::torus_vertex_at(uv, -M_PI + 2 * M_PI * i / n + 0.1, -M_PI + 2 * M_PI * j / n + 0.1));
  return ids;
}

}  // namespace

TEST(Decompose, TorusToBobWithAHandleCuttingNet) {
  const SurfaceMesh a = load("genus1/small/torus_16x8.obj");
  for (const char* bob : {"genus1/small/bob_dec300.obj", "genus1/medium/bob_tri.obj"}) {
    SCOPED_TRACE(bob);
    const SurfaceMesh b = load(bob);
    const int n = 3;
    const auto fa = torus_grid_features(a, 2, Vec3::Zero(), n);
    const auto fb = torus_grid_features(b, 1, Vec3(0.15, 0, 0), n);  // bob's hole is along y
    json j;
    for (int i = 0; i < n * n; ++i) j["features"].push_back({{"a", fa[static_cast<size_t>(i)]}, {"b", fb[static_cast<size_t>(i)]}});
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < n; ++k) {
        j["chains"].push_back({i * n + k, ((i + 1) % n) * n + k});
        j["chains"].push_back({i * n + k, i * n + (k + 1) % n});
      }
    const Decomposition d = decompose(a, b, parse_features(j));
    EXPECT_EQ(d.genus, 1);
    expect_valid(d, 9);
    for (const Patch& p : d.patches) EXPECT_EQ(p.sides.size(), 4u);
  }
}
