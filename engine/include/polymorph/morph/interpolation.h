#pragma once
// How vertices travel between their point on A and on B. `linear` keeps the Bezier trajectories
// of morph/trajectory.h as they are. `rigid` first finds the best pose taking A's feature points
// onto B's (Kabsch: rotation + translation; Umeyama with `scale`: also a uniform scale), then moves
// every vertex with the pose: p(t) = s(t) R(t) l(t) + c(t), where R(t) slerps from the identity to
// R, s(t) runs linearly from 1 to s, c(t) from A's feature centroid to B's, and l(t) is the
// vertex's straight path in the moving frame, from p_A - c_A to R^T (p_B - c_B) / s (so t = 0 is
// p_A and t = 1 is p_B exactly). The path is stored as each vertex's cubic Bezier (ends exact,
// inner points from the path's end derivatives with circular-arc handles), so every exporter
// plays it unchanged; the largest distance between the Bezier and the rigid path is measured and
// reported.

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/morph/trajectory.h"
#include "polymorph/overlay/merged_mesh.h"

namespace polymorph::morph {

enum class Interpolation { kLinear, kRigid, kArap };

struct InterpolationOptions {
  Interpolation mode = Interpolation::kLinear;
  bool scale = false;  ///< rigid and arap: also fit a uniform scale to the feature pose (--pose-scale)
  /// arap: key shapes solved (times k / (K - 1)) when the output asks for no count itself
  int arap_keyframes = 17;
};

/// Most key shapes an arap morph takes (the stream's key_offsets attribute holds 3 (K - 2)
/// components, and Draco allows 255).
constexpr int kMaxArapKeyframes = 64;

/// "linear" / "rigid" / "arap".
const char* interpolation_name(Interpolation mode);
/// \throw Error kInvalidArgument naming the value and the accepted ones.
Interpolation parse_interpolation(std::string_view name);

/// The pose taking A's feature points onto B's.
struct RigidPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double scale = 1.0;
  Vec3 centroid_a = Vec3::Zero(), centroid_b = Vec3::Zero();
  int features = 0;          ///< feature points used
  double rms_residual = 0.0; ///< RMS distance between the posed A features and B's
  double angle_deg() const;  ///< rotation angle
  /// The rigid path of a vertex with points pa, pb at parameter t in [0, 1].
  Vec3 point(const Vec3& pa, const Vec3& pb, double t) const;
};

/// Kabsch (Umeyama with `with_scale`) over the merged vertices `feature_vertex` (entries < 0 are
/// skipped), pos_a onto pos_b.
/// \throw Error kInvalidArgument when fewer than 3 features are given or they are collinear (on A
///        or on B), naming how many there are.
RigidPose fit_rigid_pose(const MergedMesh& mesh, const std::vector<int>& feature_vertex, bool with_scale);

/// What making the trajectories rigid did.
struct RigidFit {
  RigidPose pose;
  double max_deviation = 0.0;      ///< largest |Bezier - rigid path| over 33 parameters per vertex
  double relative_deviation = 0.0; ///< max_deviation / the diagonal of A's and B's bounding box
};

/// Replaces each vertex's inner control points by p0 + h p'(0) and p3 - h p'(1) of its rigid path
/// p, h = 4 tan(theta / 4) / (3 theta) for the pose's rotation angle theta (the cubic that follows a
/// circular arc best; h = 1/3, plain Hermite, without rotation), keeping p0 and p3, the time windows and the easing; the offset a user tangent gave to the
/// inner points (their distance from the straight line's) is added on top.
RigidFit make_rigid(const MergedMesh& mesh, const RigidPose& pose, Trajectories& trajectories, int threads = 1);

/// {"mode", "scale_fitted", "features", "rotation_deg", "scale", "rms_residual", "bezier_max_deviation",
///  "bezier_relative_deviation"} (linear: {"mode": "linear"}).
nlohmann::json interpolation_to_json(const InterpolationOptions& opt, const RigidFit* fit);

}  // namespace polymorph::morph
