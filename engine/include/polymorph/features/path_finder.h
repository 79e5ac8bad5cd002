#pragma once
// Fast shortest edge paths on one mesh (chain previews): adjacency packed once (CSR), then A*
// with a Euclidean heuristic and early exit per query. Queries reuse scratch arrays stamped by
// query number, so a query costs only what it visits.

#include <cstdint>
#include <mutex>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph {

struct PathResult {
  std::vector<Vertex> vertices;  ///< from `from` to `to` inclusive; empty when no path exists
  double length = 0;             ///< summed Euclidean edge lengths
  bool found() const { return !vertices.empty(); }
};

class PathFinder {
 public:
  /// Packs the adjacency of `mesh` (O(#E)). The mesh must outlive neither: positions are copied.
  explicit PathFinder(const SurfaceMesh& mesh);

  size_t n_vertices() const { return pos_.size(); }

  /// Shortest edge path from `from` to `to` (Euclidean edge weights). `blocked`, when given, has
  /// one entry per vertex; nonzero entries are not entered (the ends are always allowed).
  /// Thread-safe (queries are serialized). \throw Error kIndexOutOfRange naming the id.
  PathResult shortest_path(int from, int to, const std::vector<std::uint8_t>* blocked = nullptr) const;

 private:
  std::vector<Vec3> pos_;
  std::vector<int> offset_, adj_;
  std::vector<double> weight_;
  mutable std::mutex mutex_;
  mutable std::vector<double> dist_;
  mutable std::vector<int> parent_;
  mutable std::vector<std::uint32_t> stamp_, closed_;
  mutable std::uint32_t query_ = 0;
};

}  // namespace polymorph
