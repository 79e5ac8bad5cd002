#pragma once
// The merged-polyhedron invariants every pipeline test asserts (issue #4): closed, manifold, one
// component of the inputs' genus, areas on A and B kept, every input vertex present, no 2D flip.

#include <gtest/gtest.h>

#include "polymorph/pipeline/pipeline.h"

namespace polymorph::test {

/// Checks r's invariants; genus < 0 takes the expected genus the pipeline recorded.
inline void expect_merged_invariants(const pipeline::MorphResult& r, int genus = -1) {
  const MergedInvariants& inv = r.invariants;
  EXPECT_TRUE(inv.ok()) << inv.problem;
  EXPECT_TRUE(inv.closed);
  EXPECT_TRUE(inv.manifold);
  EXPECT_EQ(inv.components, 1);
  EXPECT_EQ(inv.genus, inv.expected_genus);
  if (genus >= 0) {
    EXPECT_EQ(inv.expected_genus, genus);
  }
  EXPECT_LT(inv.area_error_a, 1e-9);
  EXPECT_LT(inv.area_error_b, 1e-9);
  EXPECT_EQ(inv.missing_vertices_a, 0);
  EXPECT_EQ(inv.missing_vertices_b, 0);
  EXPECT_EQ(inv.flips_2d, 0);
  EXPECT_EQ(r.stats["flips"].get<int>(), 0);
}

}  // namespace polymorph::test
