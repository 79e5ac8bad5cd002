#pragma once
// Automatic feature-net completion: chains between feature pairs so that every patch is a
// triangle (hence a disk) on both meshes, from the features alone.
//
// Method: a multi-source Dijkstra from the features on each mesh gives a discrete geodesic
// Voronoi diagram; mesh faces whose three corners lie in three different regions are its
// Voronoi vertices, and the dual triangles (i, j, k) they give, oriented by the face, form a
// triangulation of the features when the features are dense enough for the surface. Triangles
// present on both meshes are kept; the remaining holes (where the two diagrams differ by an edge
// flip) are triangulated with the diagonals of least combined A+B length that keep the net a
// closed oriented triangulation without repeated chains.

#include <array>
#include <vector>

#include "polymorph/features/feature_spec.h"
#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::features {

/// Discrete geodesic Voronoi diagram of a set of source vertices.
struct VoronoiDiagram {
  std::vector<int> region;     ///< per vertex: index into the sources (-1 if unreachable)
  std::vector<double> dist;    ///< per vertex: edge-path distance to its source
  /// Adjacent region pairs (i < j) with the length of the shortest source-to-source path that
  /// crosses their common boundary: dist[u] + |uv| + dist[v] minimised over boundary edges uv.
  std::vector<std::array<int, 2>> adjacent;
  std::vector<double> adjacent_length;
  /// Dual triangles (i, j, k), counter-clockwise, one per mesh face with three regions.
  std::vector<std::array<int, 3>> triangles;
};

/// \pre every source is a valid vertex of `mesh`, no source twice.
VoronoiDiagram geodesic_voronoi(const SurfaceMesh& mesh, const std::vector<Vertex>& sources);

struct CompletionOptions {
  /// Chains the person already drew (feature index pairs); they are kept and count as edges.
  std::vector<std::array<int, 2>> existing;
  /// Feature pairs that must not be joined (chains that failed to route on an earlier try).
  std::vector<std::array<int, 2>> forbidden;
};

struct CompletedNet {
  std::vector<std::array<int, 2>> chains;  ///< all chains (existing first, then added)
  std::vector<bool> added;                 ///< per chain: added by completion
  std::vector<std::array<int, 3>> triangles;  ///< the patches as feature triangles (CCW on A)
  double length_a = 0, length_b = 0;       ///< summed dual lengths of the added chains
};

/// Completes the net of features (feature i = vertex fa[i] on A, fb[i] on B).
/// \throw Error kInvalidFeatures when there are too few features (fewer than 3 on genus 0,
///        fewer than 7 on genus 1: the smallest torus triangulation) or when they are packed so
///        that no common triangulation exists (names how many triangles were missing).
CompletedNet complete_net(const SurfaceMesh& a, const std::vector<Vertex>& fa, const SurfaceMesh& b,
                          const std::vector<Vertex>& fb, int genus, const CompletionOptions& opt = {});

/// The feature spec with the chains completion adds appended after the given ones (their
/// `origin` is "added[k]"); options.complete_net is cleared. Features are resolved on both
/// meshes as for routing. \throw Error as complete_net and resolve_features.
FeatureSpec complete_feature_spec(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                                  const std::vector<std::array<int, 2>>& forbidden = {},
                                  CompletedNet* report = nullptr);

}  // namespace polymorph::features
