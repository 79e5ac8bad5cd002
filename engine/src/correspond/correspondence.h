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

 private:
  /// One rigid start carried through the warp.
  struct Fit {
    Similarity rigid;   ///< A onto B
    RbfWarp warp;       ///< in B's frame, after rigid
    double rigid_rms = 0.0;
    double forward_rms = 0.0, backward_rms = 0.0;  ///< after the warp, / B's diagonal
    int rounds = 0;
    double quality() const { return forward_rms + backward_rms; }
  };
  std::vector<IcpFit> rigid_candidates(const std::vector<Vec3>& pa, const std::vector<Vec3>& pb);
  Fit fit_nonrigid(const IcpFit& start, const std::vector<Vec3>& pa, const std::vector<Vec3>& pb) const;
  /// Closest-point constraints of one round (A's controls onto B, B's onto the warped A) and
  /// the RMS distances of each side (unmatched controls count as kUnmatched).
  void match_controls(const Fit& fit, std::vector<Vec3>& src, std::vector<Vec3>& dst, double* forward_rms,
                      double* backward_rms) const;
  /// A's vertex after the similarity and the warp, and its normal there.
  static Vec3 warped(const Fit& f, const Vec3& p) { return f.warp.apply(f.rigid.apply(p)); }
  Vec3 warped(Vertex va) const { return warped(fit_, a_.position(va)); }
  Vec3 warped_normal(const Fit& f, Vertex va) const {
    return f.warp.warp_normal(f.rigid.apply(a_.position(va)), f.rigid.rotation * normals_a_[static_cast<size_t>(va.idx())]);
  }
  /// Both at once.
  void warp_vertex(const Fit& f, Vertex va, Vec3* y, Vec3* n) const {
    f.warp.apply(f.rigid.apply(a_.position(va)), f.rigid.rotation * normals_a_[static_cast<size_t>(va.idx())], y, n);
  }
  /// The closest point of B from p, facing like n when such a face is not much farther.
  SurfaceHit land(const Vec3& p, const Vec3& n) const;
  void build_back_map();

  const SurfaceMesh& a_;
  const SurfaceMesh& b_;
  SuggestOptions options_;
  double diag_a_ = 1.0, diag_b_ = 1.0;
  std::vector<Vec3> normals_a_, normals_b_;
  TriangleTree tree_b_;  ///< B's faces: where warped points land
  std::vector<Vertex> controls_a_, controls_b_;  ///< spread vertices: the warp's closest-point constraints
  std::vector<Vertex> dense_a_;                  ///< A's vertices (a subsample on large meshes) B's controls land on
  Fit fit_;
  Alignment alignment_;
  // Warped A vertices (a subsample on large meshes) for the mutual check B -> A.
  PointTree back_;
  std::vector<int> back_vertex_;
};

}  // namespace polymorph::correspond
