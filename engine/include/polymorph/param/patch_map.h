#pragma once
// A patch pair mapped onto one regular polygon. Contract between param (producer) and
// overlay (consumer).

#include <array>
#include <vector>

#include "polymorph/decompose/decomposition.h"

namespace polymorph {

/// One side of the polygon: part [t0, t1] (forward arc-length parameters) of one chain.
/// Usually t0 = 0, t1 = 1; patches bounded by fewer than 3 chains get extra corners, which cut a
/// chain into several polygon sides.
struct PolygonSide {
  int chain = -1;
  bool reversed = false;  ///< the polygon side runs from chain parameter t1 down to t0
  double t0 = 0.0, t1 = 1.0;
};

/// One mesh's half of a mapped patch. Local vertex ids index `vertices` and `uv`.
struct MappedPatchSide {
  std::vector<Vertex> vertices;               ///< global vertex (of the refined mesh) per local id
  std::vector<Vec2> uv;                       ///< position in the polygon
  std::vector<std::array<int, 3>> triangles;  ///< local ids, counter-clockwise in the plane
  std::vector<Face> faces;                    ///< global face per triangle
  /// Boundary loop (local ids), counter-clockwise, starting at polygon corner 0.
  std::vector<int> boundary;
  /// Per boundary entry: the polygon side it starts (corner) or lies on, and its forward
  /// arc-length parameter on that side's chain (shared by both patches beside the chain, so the
  /// same chain vertex has the same parameter in both; A and B vertices with equal parameter are
  /// the same point).
  std::vector<int> boundary_side;
  std::vector<double> boundary_chain_t;
};

struct PatchMapStats {
  int flips = 0;                 ///< inverted or zero-area triangles in the plane (must be 0)
  double area_distortion = 0.0;  ///< RMS of log(2D area share / 3D area share) over triangles
  double angle_distortion = 0.0; ///< mean |2D angle - 3D angle| in radians
  int iterations = 0;            ///< reweighting iterations (area mapping)
  bool started_from_uniform = false;  ///< area mapping: the mean-value start flipped
                                      ///< numerically, so the reweighting started from Tutte's weights
};

struct PatchMap {
  int patch = -1;
  std::vector<Vec2> corners;         ///< regular polygon corners on the unit circle, CCW
  std::vector<PolygonSide> sides;    ///< side k runs from corners[k] to corners[(k+1) % n]
  MappedPatchSide a, b;
  PatchMapStats stats_a, stats_b;
};

}  // namespace polymorph
