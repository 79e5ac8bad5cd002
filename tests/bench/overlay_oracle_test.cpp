// Correctness oracle against CGAL (issue 8): on a small real pair, every patch's overlay must
// have the same numbers of vertices, edges and faces as CGAL::overlay of the two exact
// Arrangement_2 built from the same A and B maps (tests/bench/cgal_peer.h says how points and
// counts are made comparable), and our mean-value map must agree with CGAL's
// Mean_value_coordinates_parameterizer_3 under the same fixed polygon border.

#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "cgal_peer.h"
#include "fixtures.h"
#include "net_cases.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/io/load.h"
#include "polymorph/overlay/overlay.h"
#include "polymorph/param/map_patches.h"

namespace polymorph {
namespace {

struct MappedPair {
  Decomposition d;
  MappingPlan plan;
};

MappedPair spot_blub() {
  const SurfaceMesh a = io::load_mesh_file(test::shared_data("genus0/small/spot_dec300.obj")).mesh;
  const SurfaceMesh b = io::load_mesh_file(test::shared_data("genus0/small/blub_dec300.obj")).mesh;
  std::ifstream in(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json");
  const FeatureSpec spec = parse_features(nlohmann::json::parse(in));
  MappedPair m{decompose(a, b, spec), {}};
  m.plan = prepare_for_mapping(m.d);
  return m;
}

MappedPair blob_pair() {
  const SurfaceMesh a = test::mesh_of(test::blob_data(12, 1));
  const SurfaceMesh b = test::mesh_of(test::blob_data(10, 2));
  MappedPair m{decompose(a, b, parse_features(test::octahedral_net(a, b))), {}};
  m.plan = prepare_for_mapping(m.d);
  return m;
}

void expect_overlay_counts_match(const MappedPair& m) {
  ASSERT_GE(m.d.patches.size(), 8u);
  for (size_t p = 0; p < m.d.patches.size(); ++p) {
    SCOPED_TRACE("patch " + std::to_string(p));
    const PatchMap map = map_patch(m.d, m.plan, static_cast<int>(p));
    const PlanarOverlay ours = overlay_patch(map);
    const bench::ArrangementCounts oc = bench::overlay_arrangement_counts(ours);
    EXPECT_EQ(oc.vertices - oc.edges + oc.faces, 2) << "Euler characteristic of our arrangement";
    // More vertices than either input: the two nets cross.
    EXPECT_GT(oc.vertices, static_cast<long>(std::max(map.a.uv.size(), map.b.uv.size())));
    EXPECT_GE(oc.faces - 1, static_cast<long>(std::max(map.a.triangles.size(), map.b.triangles.size())));
    bench::CgalOverlay cgal(map, ours.stats.snap_bits);
    cgal.build();
    const bench::ArrangementCounts cc = cgal.overlay();
    EXPECT_EQ(oc.vertices, cc.vertices);
    EXPECT_EQ(oc.edges, cc.edges);
    EXPECT_EQ(oc.faces, cc.faces);
    EXPECT_EQ(ours.stats.cells + 1, cc.faces) << "cells of our overlay and bounded faces of CGAL's";
  }
}

TEST(OverlayOracle, SpotBlubCountsEqualCgal) { expect_overlay_counts_match(spot_blub()); }

TEST(OverlayOracle, ProceduralBlobCountsEqualCgal) { expect_overlay_counts_match(blob_pair()); }

TEST(MappingOracle, MeanValueMatchesCgal) {
  const MappedPair m = spot_blub();
  MappingOptions opt;
  opt.method = MappingMethod::kMeanValue;
  for (size_t p = 0; p < m.d.patches.size(); ++p) {
    SCOPED_TRACE("patch " + std::to_string(p));
    const PatchMap map = map_patch(m.d, m.plan, static_cast<int>(p), opt);
    for (const auto& [side, mesh] : {std::pair{&map.a, &m.d.mesh_a}, std::pair{&map.b, &m.d.mesh_b}}) {
      bench::CgalMeanValueMap cgal(*mesh, *side);
      cgal.parameterize();
      const std::vector<Vec2> uv = cgal.uv();
      ASSERT_EQ(uv.size(), side->uv.size());
      EXPECT_EQ(bench::count_flips(uv, side->triangles), 0);
      EXPECT_EQ(bench::count_flips(side->uv, side->triangles), 0);
      double worst = 0.0;
      for (size_t v = 0; v < uv.size(); ++v) worst = std::max(worst, (uv[v] - side->uv[v]).norm());
      // Same weights, same border, both solved to round-off: the maps agree far below the
      // polygon's size (circumradius 1).
      EXPECT_LT(worst, 1e-6);
      cgal.parameterize(bench::CgalMeanValueMap::Solver::kSparseLu);
      const std::vector<Vec2> lu = cgal.uv();
      worst = 0.0;
      for (size_t v = 0; v < lu.size(); ++v) worst = std::max(worst, (lu[v] - side->uv[v]).norm());
      EXPECT_LT(worst, 1e-6) << "CGAL with SparseLU";
    }
  }
}

}  // namespace
}  // namespace polymorph
