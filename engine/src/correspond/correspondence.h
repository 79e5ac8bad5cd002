#pragma once
// The map from A to B that suggestions are read from (internal; suggest.h describes the method):
// a similarity of A onto B, then a smooth warp, then the closest point of B facing the same way.

#include <vector>

#include "polymorph/correspond/suggest.h"
#include "similarity.h"
#include "spatial.h"
#include "warp.h"

namespace polymorph::correspond {

/// Area-weighted unit vertex normals.
std::vector<Vec3> vertex_normals(const SurfaceMesh& mesh);
/// Length of the bounding-box diagonal (1 for a mesh without extent).
double bbox_diagonal(const SurfaceMesh& mesh);

class CorrespondenceModel {
 public:
  /// fa[i] on A corresponds to fb[i] on B (the picked features, resolved to vertices).
  CorrespondenceModel(const SurfaceMesh& a, const SurfaceMesh& b, const std::vector<Vertex>& fa,
                      const std::vector<Vertex>& fb, const SuggestOptions& options);

  Partner partner(Vertex va) const;
  const Alignment& alignment() const { return alignment_; }
  const std::vector<Vec3>& normals_b() const { return normals_b_; }

 private:
  void align_rigid(const std::vector<Vertex>& fa, const std::vector<Vertex>& fb);
  void refine_nonrigid(const std::vector<Vertex>& fa, const std::vector<Vertex>& fb);
  /// A's vertex after the similarity and the warp, and its normal there.
  Vec3 warped(Vertex va) const { return warp_.apply(rigid_.apply(a_.position(va))); }
  Vec3 warped_normal(Vertex va) const {
    return warp_.warp_normal(rigid_.apply(a_.position(va)), rigid_.rotation * normals_a_[static_cast<size_t>(va.idx())]);
  }
  /// The closest point of B from p, facing like n when such a face is not much farther.
  SurfaceHit land(const Vec3& p, const Vec3& n) const;
  void build_back_map();

  const SurfaceMesh& a_;
  const SurfaceMesh& b_;
  SuggestOptions options_;
  double diag_a_ = 1.0, diag_b_ = 1.0;
  std::vector<Vec3> normals_a_, normals_b_;
  TriangleTree tree_a_, tree_b_;
  Similarity rigid_;  ///< A onto B
  RbfWarp warp_;      ///< in B's frame, after rigid_
  Alignment alignment_;
  // Warped A vertices (a subsample on large meshes) for the mutual check B -> A.
  PointTree back_;
  std::vector<int> back_vertex_;
};

}  // namespace polymorph::correspond
