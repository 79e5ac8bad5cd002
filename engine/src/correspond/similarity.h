#pragma once
// Rigid alignment pieces of the correspondence module (internal): the weighted similarity
// (rotation, translation, uniform scale) between point pairs, a surface's principal frame, area-
// weighted surface samples, and symmetric rigid ICP with scale between two meshes.

#include <cstdint>
#include <optional>
#include <vector>

#include "spatial.h"

namespace polymorph::correspond {

/// x -> scale * rotation * x + translation.
struct Similarity {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Vec3 translation = Vec3::Zero();
  double scale = 1.0;
  Vec3 apply(const Vec3& x) const { return scale * (rotation * x) + translation; }
  Similarity inverse() const;
};

/// The weighted least-squares similarity taking src[i] onto dst[i] (Umeyama; proper rotations
/// only). `weights` empty: all 1. nullopt when the pairs do not fix a rotation (fewer than 3, or
/// the src or dst points collinear) or the weights sum to zero.
std::optional<Similarity> fit_similarity(const std::vector<Vec3>& src, const std::vector<Vec3>& dst,
                                         const std::vector<double>& weights, bool with_scale);

/// Area-weighted centroid and principal axes of a surface (columns of `axes`, largest variance
/// first, a proper rotation).
struct PrincipalFrame {
  Vec3 centroid = Vec3::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
  Vec3 variances = Vec3::Zero();
  double area = 0.0;
};
PrincipalFrame principal_frame(const SurfaceMesh& mesh);

/// Points spread over a surface by area (deterministic for a seed), with their face normals.
struct SurfaceSamples {
  std::vector<Vec3> points, normals;
};
SurfaceSamples sample_surface(const SurfaceMesh& mesh, int count, std::uint32_t seed);

/// Dense samples of a surface with a k-d tree over them: what ICP matches against (nearest
/// sample; cheaper than the closest point on the faces when the pose is still far off).
struct SampleCloud {
  SurfaceSamples samples;
  PointTree tree;
  SampleCloud() = default;
  explicit SampleCloud(SurfaceSamples s) : samples(std::move(s)), tree(samples.points) {}
};

/// What symmetric ICP works on: the moving samples and the dense clouds of both meshes, and the
/// picked pairs (A point, B point), which pull with `pair_weight` together (relative to all samples).
struct IcpProblem {
  const SurfaceSamples* a = nullptr;
  const SurfaceSamples* b = nullptr;
  const SampleCloud* cloud_a = nullptr;
  const SampleCloud* cloud_b = nullptr;
  std::vector<Vec3> pair_a, pair_b;
  double pair_weight = 0.0;
  double diag_b = 1.0;  ///< B's bounding-box diagonal: the unit of the scores
  int iterations = 40;
  int threads = 2;
};

struct IcpFit {
  Similarity transform;   ///< A onto B
  double rms = 0.0;        ///< symmetric RMS closest-point distance / diag_b (trimmed)
  double normal_agreement = 0.0;  ///< mean n_a . n_b over the matched samples
  double score = 0.0;      ///< lower is better: rms plus a penalty for facing the wrong way
  int iterations = 0;
};

/// Rigid ICP with uniform scale from `start`: each round matches A's samples to their nearest
/// points of B's cloud and B's to A's (both directions, so the scale cannot collapse), drops the
/// worst 10% of each side and refits the similarity.
IcpFit symmetric_icp(const IcpProblem& problem, const Similarity& start);

}  // namespace polymorph::correspond
