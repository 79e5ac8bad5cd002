// Decomposition of two meshes into corresponding disk patches, on procedural and real pairs.

#include <gtest/gtest.h>

#include <cstdlib>
#include <map>

#include "fixtures.h"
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

/// Octahedral net: features = farthest vertex along +-x, +-y, +-z from the bounding-box centre,
/// given as 3D points; chains = the 12 octahedron edges.
json octahedral_net(const SurfaceMesh& a, const SurfaceMesh& b) {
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
  json j;
  for (int i = 0; i < 6; ++i)
    j["features"].push_back({{"a", {ea[static_cast<size_t>(i)].x(), ea[static_cast<size_t>(i)].y(), ea[static_cast<size_t>(i)].z()}},
                             {"b", {eb[static_cast<size_t>(i)].x(), eb[static_cast<size_t>(i)].y(), eb[static_cast<size_t>(i)].z()}}});
  j["chains"] = json::parse("[[0,2],[0,3],[0,4],[0,5],[1,2],[1,3],[1,4],[1,5],[2,4],[2,5],[3,4],[3,5]]");
  return j;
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
    json j = octahedral_net(a, b);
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
  const Decomposition d = decompose(a, b, parse_features(octahedral_net(a, b)));
  expect_valid(d, 8);
  for (size_t f = 0; f < d.rotation.size(); ++f) EXPECT_EQ(d.rotation[f].size(), 4u);
}

TEST(Decompose, SummaryJson) {
  const SurfaceMesh a = test::mesh_of(test::octahedron_data());
  const SurfaceMesh b = test::mesh_of(test::sphere_data(2));
  const Decomposition d = decompose(a, b, parse_features(octahedral_net(a, b)));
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
