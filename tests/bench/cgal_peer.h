#pragma once
// CGAL peers of our mapping and overlay stages (issue 8), on the same patches. The CGAL code
// lives in cgal_peer.cpp only (its headers are heavy), behind these CGAL-free types, in the
// static library polymorph_cgal_peer used by the peer benchmark and the overlay oracle test.
//
// Mapping peer: CGAL::Surface_mesh_parameterization::Mean_value_coordinates_parameterizer_3
// (default solver: Eigen BiCGSTAB + IncompleteLUT) on a CGAL Surface_mesh of one patch side,
// with a border parameterizer that puts every boundary vertex where our map put it (the regular
// polygon, chain vertices by arc length).
//
// Overlay peer: CGAL::overlay of two Arrangement_2<Arr_segment_traits_2<Epeck>>, one holding
// every edge of the A triangulation of a patch, the other every edge of B. The input points are
// those our overlay decides on: interior points rounded to the grid of 2^-snap_bits that
// overlay_patch used, boundary points exactly on their polygon side at their side parameter
// (corner + s (next corner - corner), exact), and B boundary points identified with A boundary
// points whose chain parameters are within the tolerance overlay_patch uses (1e-9).

#include <memory>
#include <vector>

#include "polymorph/overlay/overlay.h"
#include "polymorph/param/patch_map.h"

namespace polymorph::bench {

/// Vertices, edges and faces of a planar arrangement (faces include the unbounded one).
struct ArrangementCounts {
  long vertices = 0, edges = 0, faces = 0;
  bool operator==(const ArrangementCounts&) const = default;
};

/// The arrangement of our overlay of one patch, before the triangulation of its convex cells:
/// vertices are the overlay's vertices; edges are the triangle edges that lie on an input edge
/// of A or of B (both ends on one input edge: an input vertex is on its incident edges, an
/// overlay vertex with a_edge / b_edge on that edge), so the diagonals added inside cells are
/// left out; faces are the classes of triangles joined across diagonals (union-find), plus the
/// unbounded face. Counted independently, so V - E + F = 2 is a check, not an assumption.
ArrangementCounts overlay_arrangement_counts(const PlanarOverlay& overlay);

/// The CGAL overlay of one patch: input segments are built at construction (untimed part),
/// build() makes the two arrangements, overlay() runs CGAL::overlay on them.
class CgalOverlay {
 public:
  /// snap_bits: the grid overlay_patch used for this patch (PlanarOverlayStats::snap_bits).
  CgalOverlay(const PatchMap& map, int snap_bits);
  ~CgalOverlay();
  CgalOverlay(CgalOverlay&&) noexcept;
  CgalOverlay& operator=(CgalOverlay&&) noexcept;

  /// Inserts the A and the B segments into two arrangements (insert_non_intersecting_curves:
  /// the edges of one triangulation meet at end points only). Drops a previous overlay.
  void build();
  /// CGAL::overlay of the two arrangements (build() first); returns its counts.
  ArrangementCounts overlay();
  /// Counts of the last overlay().
  ArrangementCounts counts() const;
  size_t segments_a() const;
  size_t segments_b() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// CGAL's mean-value map of one side of a mapped patch, boundary fixed where `side.uv` has it.
class CgalMeanValueMap {
 public:
  CgalMeanValueMap(const SurfaceMesh& mesh, const MappedPatchSide& side);
  ~CgalMeanValueMap();
  CgalMeanValueMap(CgalMeanValueMap&&) noexcept;
  CgalMeanValueMap& operator=(CgalMeanValueMap&&) noexcept;

  enum class Solver {
    kDefault,   ///< CGAL's default: Eigen BiCGSTAB preconditioned by IncompleteLUT
    kSparseLu,  ///< Eigen SparseLU (COLAMD ordering), a direct solver
  };
  /// Runs CGAL::Surface_mesh_parameterization::parameterize.
  /// \throw polymorph::Error kMappingFailed when CGAL reports an error.
  void parameterize(Solver solver = Solver::kDefault);
  /// uv per local vertex id of the side (after parameterize()).
  std::vector<Vec2> uv() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Inverted or zero-area triangles of `triangles` at `uv` (exact orientation).
int count_flips(const std::vector<Vec2>& uv, const std::vector<std::array<int, 3>>& triangles);

}  // namespace polymorph::bench
