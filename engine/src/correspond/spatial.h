#pragma once
// Spatial queries of the correspondence module (internal): the closest point on a triangle mesh
// (a bounding-volume hierarchy over its faces, optionally only over faces whose normal agrees
// with a given direction) and the nearest of a point set (a k-d tree).

#include <array>
#include <cstdint>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::correspond {

/// Where a query point lands on a mesh.
struct SurfaceHit {
  int face = -1;                  ///< -1 when nothing was found (empty tree, or no face passes the filter)
  Vec3 point = Vec3::Zero();      ///< closest point on that face
  Vec3 bary = Vec3::Zero();       ///< barycentric coordinates w.r.t. SurfaceMesh::vertices(face)
  double dist2 = 0.0;             ///< squared distance to the query
  bool found() const { return face >= 0; }
};

/// A bounding-volume hierarchy over the faces of a mesh (positions copied: the tree does not
/// keep a reference). Built in O(F log F); a query visits the boxes nearest first.
class TriangleTree {
 public:
  TriangleTree() = default;
  /// `positions` may differ from mesh.positions() (a warped copy with the same connectivity).
  TriangleTree(const SurfaceMesh& mesh, const std::vector<Vec3>& positions);
  explicit TriangleTree(const SurfaceMesh& mesh) : TriangleTree(mesh, mesh.positions()) {}

  /// The closest point of the surface to p.
  SurfaceHit closest(const Vec3& p) const { return closest_filtered(p, nullptr, -2.0); }
  /// The closest point among faces whose unit normal n has n . normal >= min_dot (normal is a
  /// unit vector); falls back to no hit when none qualifies.
  SurfaceHit closest_facing(const Vec3& p, const Vec3& normal, double min_dot) const {
    return closest_filtered(p, &normal, min_dot);
  }
  const Vec3& face_normal(int f) const { return normals_[static_cast<size_t>(f)]; }
  size_t size() const { return normals_.size(); }

 private:
  struct Node {
    double lo[3], hi[3];       ///< box
    int first = 0, count = 0;  ///< leaf: range in leaf order; inner: count = 0, children first and first + 1
  };
  SurfaceHit closest_filtered(const Vec3& p, const Vec3* normal, double min_dot) const;
  void build(std::vector<Vec3>& centroids);
  void fit_boxes();

  // In leaf order (slot i holds face order_[i]): 9 corner coordinates and 3 normal coordinates
  // per face, as plain doubles so the query loop is tight in every build type.
  std::vector<double> corners_, slot_normals_;
  std::vector<Vec3> normals_;  ///< unit face normals by face id
  std::vector<int> order_;     ///< faces in leaf order
  std::vector<Node> nodes_;
};

/// A k-d tree over points; nearest() returns the index of the closest point (-1 when empty).
class PointTree {
 public:
  PointTree() = default;
  explicit PointTree(const std::vector<Vec3>& points);
  int nearest(const Vec3& p, double* dist2 = nullptr) const;
  size_t size() const { return index_.size(); }

 private:
  void build(std::vector<Vec3>& pts, int begin, int end);
  // Slot i of the implicit tree (the median of its range): coordinates xyz_[3i..3i+2], the
  // point's original index index_[i], the split axis axis_[i].
  std::vector<double> xyz_;
  std::vector<int> index_;
  std::vector<std::uint8_t> axis_;
};

}  // namespace polymorph::correspond
