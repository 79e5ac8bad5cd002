#pragma once
// Does the morphing surface pass through itself? A BVH over the triangles at one instant finds
// the candidate pairs (overlapping boxes), an exact-enough segment/triangle test decides.
// Triangles that share a vertex are not tested against each other.

#include <array>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/morph/trajectory.h"

namespace polymorph::morph {

struct SelfIntersectionResult {
  double time = 0.0;
  size_t pairs = 0;                               ///< intersecting face pairs (up to max_pairs)
  std::vector<std::pair<int, int>> examples;      ///< the first few pairs (face ids)
  std::vector<Vec3> points;                       ///< a point on each example's intersection
  bool truncated = false;                         ///< counting stopped at max_pairs
};

struct SelfIntersectionOptions {
  size_t max_pairs = 100000;  ///< stop counting after this many
  size_t max_examples = 10;
};

/// Intersecting, non-adjacent face pairs of the triangles `faces` at `positions`.
SelfIntersectionResult find_self_intersections(const std::vector<Vec3>& positions,
                                               const std::vector<std::array<int, 3>>& faces,
                                               const SelfIntersectionOptions& opt = {});

/// The check at K times k / (K - 1), k = 0..K-1 (K >= 2), of the morph.
std::vector<SelfIntersectionResult> check_self_intersections(const Trajectories& trajectories,
                                                             const std::vector<std::array<int, 3>>& faces, int samples,
                                                             const SelfIntersectionOptions& opt = {});

/// [{"time", "intersecting_pairs", "truncated", "examples": [{"faces": [f, g], "point": [x, y, z]}]}]
nlohmann::json self_intersections_json(const std::vector<SelfIntersectionResult>& results);

}  // namespace polymorph::morph
