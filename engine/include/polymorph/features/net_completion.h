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
#include "polymorph/features/routing.h"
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

/// Integer 1-cocycle of a genus-1 mesh from a tree-cotree decomposition: per edge, the signed
/// crossings of halfedge(e, 0) with the two dual generator cycles. The sum along a closed edge
/// path is its homology class in Z^2 (zero exactly when the path is null-homologous).
std::vector<std::array<int, 2>> torus_cocycle(const SurfaceMesh& mesh);

/// A genus-1 net built by cutting the handle first: two generator loops through a common base
/// feature (a cycle of chains each, crossing once, transversally, at the base), embedded on both
/// meshes with the same order of their chains around the base, cut the torus into one disk; the
/// remaining chains triangulate that disk (shortest combined A+B length first, no two chains
/// between the same features), as on a sphere.
struct TorusNet {
  SurfaceMesh mesh_a, mesh_b;            ///< the inputs refined where the loops were embedded
  std::vector<Vertex> fa, fb;            ///< feature vertices on mesh_a, mesh_b
  std::vector<std::array<int, 2>> chains;  ///< loop chains first (loop_a, then loop_b), then the rest
  size_t n_loop_chains = 0;
  std::vector<std::vector<Vertex>> loop_path_a, loop_path_b;  ///< embedded paths of the loop chains
  std::vector<int> loop_a, loop_b;       ///< features along each loop, starting at the base
  std::vector<std::array<int, 3>> triangles;  ///< patches as feature triangles (CCW on A)
  Rotation rotation;                     ///< target rotation (darts over `chains`)
};

/// \throw Error kInvalidFeatures naming what failed: fewer than 7 features, no pair of loops
///        through features that cut the handle on both meshes alike, or no triangulation of the
///        cut disk without repeating a chain.
TorusNet complete_torus_net(const SurfaceMesh& a, const std::vector<Vertex>& fa, const SurfaceMesh& b,
                            const std::vector<Vertex>& fb, const CompletionOptions& opt = {});

/// The feature spec with the chains completion adds appended after the given ones (their
/// `origin` is "added[k]"); options.complete_net is cleared. Features are resolved on both
/// meshes as for routing. \throw Error as complete_net and resolve_features.
FeatureSpec complete_feature_spec(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec,
                                  const std::vector<std::array<int, 2>>& forbidden = {},
                                  CompletedNet* report = nullptr);

}  // namespace polymorph::features
