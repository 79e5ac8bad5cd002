// Rigid interpolation (morph/interpolation.h): the feature pose by Kabsch / Umeyama, then each
// vertex's Bezier fitted through its rigid path.

#include "polymorph/morph/interpolation.h"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "polymorph/core/error.h"
#include "polymorph/core/parallel.h"

namespace polymorph::morph {
namespace {

constexpr int kDeviationSamples = 33;

// The pose at parameter t: rotation, scale and centroid.
struct Frame {
  Eigen::Matrix3d rotation;
  double scale;
  Vec3 centroid;
};

Frame frame_at(const RigidPose& pose, double t) {
  const Eigen::Quaterniond q(pose.rotation);
  return {Eigen::Quaterniond::Identity().slerp(t, q).toRotationMatrix(), 1.0 + t * (pose.scale - 1.0),
          (1.0 - t) * pose.centroid_a + t * pose.centroid_b};
}

Vec3 point_in(const RigidPose& pose, const Frame& f, const Vec3& pa, const Vec3& pb, double t) {
  const Vec3 la = pa - pose.centroid_a;
  const Vec3 lb = pose.rotation.transpose() * (pb - pose.centroid_b) / pose.scale;
  return f.scale * (f.rotation * ((1.0 - t) * la + t * lb)) + f.centroid;
}

Vec3 bezier(const Vec3& p0, const Vec3& p1, const Vec3& p2, const Vec3& p3, double t) {
  const double u = 1.0 - t;
  return u * u * u * p0 + 3.0 * u * u * t * p1 + 3.0 * u * t * t * p2 + t * t * t * p3;
}

// Second singular value relative to the first of the centered points: 0 when collinear.
double spread(const std::vector<Vec3>& pts, const Vec3& c) {
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Vec3& p : pts) cov += (p - c) * (p - c).transpose();
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(cov).singularValues();
  return sv(0) > 0.0 ? sv(1) / sv(0) : 0.0;
}

}  // namespace

const char* interpolation_name(Interpolation mode) {
  switch (mode) {
    case Interpolation::kRigid: return "rigid";
    case Interpolation::kArap: return "arap";
    case Interpolation::kLinear: break;
  }
  return "linear";
}

Interpolation parse_interpolation(std::string_view name) {
  if (name == "linear") return Interpolation::kLinear;
  if (name == "rigid") return Interpolation::kRigid;
  if (name == "arap") return Interpolation::kArap;
  throw Error(ErrorCode::kInvalidArgument, "interpolation expects linear, rigid or arap, got '" + std::string(name) + "'",
              {{"field", "interpolation"}});
}

double RigidPose::angle_deg() const {
  return Eigen::AngleAxisd(Eigen::Quaterniond(rotation)).angle() * 180.0 / 3.14159265358979323846;
}

Vec3 RigidPose::point(const Vec3& pa, const Vec3& pb, double t) const { return point_in(*this, frame_at(*this, t), pa, pb, t); }

RigidPose fit_rigid_pose(const MergedMesh& mesh, const std::vector<int>& feature_vertex, bool with_scale) {
  std::vector<Vec3> a, b;
  for (int v : feature_vertex) {
    if (v < 0) continue;
    if (static_cast<size_t>(v) >= mesh.n_vertices())
      throw Error(ErrorCode::kInvalidArgument, "rigid interpolation: feature vertex " + std::to_string(v) + " is not a merged vertex");
    a.push_back(mesh.pos_a[static_cast<size_t>(v)]);
    b.push_back(mesh.pos_b[static_cast<size_t>(v)]);
  }
  const int n = static_cast<int>(a.size());
  if (n < 3)
    throw Error(ErrorCode::kInvalidArgument,
                "rigid interpolation needs at least 3 non-collinear features; the morph has " + std::to_string(n),
                {{"features", n}});
  RigidPose pose;
  pose.features = n;
  for (int i = 0; i < n; ++i) pose.centroid_a += a[static_cast<size_t>(i)], pose.centroid_b += b[static_cast<size_t>(i)];
  pose.centroid_a /= n;
  pose.centroid_b /= n;
  constexpr double kCollinear = 1e-9;
  const double sa = spread(a, pose.centroid_a), sb = spread(b, pose.centroid_b);
  if (sa < kCollinear || sb < kCollinear)
    throw Error(ErrorCode::kInvalidArgument,
                "rigid interpolation needs at least 3 non-collinear features; the " + std::to_string(n) + " features are collinear on " +
                    (sa < kCollinear ? "A" : "B"),
                {{"features", n}});
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  double var_a = 0.0;
  for (int i = 0; i < n; ++i) {
    const Vec3 da = a[static_cast<size_t>(i)] - pose.centroid_a, db = b[static_cast<size_t>(i)] - pose.centroid_b;
    h += db * da.transpose();
    var_a += da.squaredNorm();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d(1.0, 1.0, (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0);
  pose.rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  if (with_scale && var_a > 0.0) pose.scale = svd.singularValues().dot(d) / var_a;
  if (!(pose.scale > 0.0)) pose.scale = 1.0;
  double sq = 0.0;
  for (int i = 0; i < n; ++i)
    sq += (pose.scale * pose.rotation * (a[static_cast<size_t>(i)] - pose.centroid_a) + pose.centroid_b - b[static_cast<size_t>(i)])
              .squaredNorm();
  pose.rms_residual = std::sqrt(sq / n);
  return pose;
}

RigidFit make_rigid(const MergedMesh& mesh, const RigidPose& pose, Trajectories& tr, int threads) {
  const size_t n = tr.size();
  if (n != mesh.n_vertices())
    throw Error(ErrorCode::kInvalidArgument, "rigid interpolation: " + std::to_string(n) + " trajectories for " +
                                                 std::to_string(mesh.n_vertices()) + " merged vertices");
  std::array<Frame, kDeviationSamples> frames;
  for (int k = 0; k < kDeviationSamples; ++k) frames[static_cast<size_t>(k)] = frame_at(pose, k / (kDeviationSamples - 1.0));
  // Hermite ends with the rigid path's own derivatives, the handles stretched by the circular-arc
  // factor 4 tan(theta / 4) / theta (1 for no rotation): a rotating point stays within 0.16% of
  // its circle's radius up to 120 degrees, where interpolating the path at t = 1/3 and 2/3 would
  // cut 0.5% inside it (and the enclosed volume by 1%).
  const Eigen::AngleAxisd aa(Eigen::Quaterniond(pose.rotation));
  const double theta = aa.angle();
  const Vec3 omega = theta * aa.axis();
  const double handle = (theta > 1e-9 ? 4.0 * std::tan(theta / 4.0) / theta : 1.0) / 3.0;
  const Vec3 dc = pose.centroid_b - pose.centroid_a;
  const double ds = pose.scale - 1.0;
  // Chunks of vertices, each with its own maximum (the result does not depend on the budget).
  const size_t chunk = 4096, n_chunks = (n + chunk - 1) / chunk;
  std::vector<double> chunk_max(n_chunks, 0.0);
  parallel::for_each_index(n_chunks, threads, [&](size_t c) {
    double worst = 0.0;
    for (size_t v = c * chunk; v < std::min(n, (c + 1) * chunk); ++v) {
      const Vec3 &p0 = tr.p0[v], &p3 = tr.p3[v];
      const Vec3 pa = mesh.pos_a[v], pb = mesh.pos_b[v];
      // The user's offset of the inner points from the straight line's.
      const Vec3 off1 = tr.p1[v] - (p0 + (p3 - p0) / 3.0), off2 = tr.p2[v] - (p3 + (p0 - p3) / 3.0);
      // p(t) = s(t) R(t) l(t) + c(t), R(t) = exp(t [omega]x): p' = s' R l + s omega x (R l) + s R l' + c'.
      const Vec3 la = pa - pose.centroid_a;
      const Vec3 lb = pose.rotation.transpose() * (pb - pose.centroid_b) / pose.scale;
      const Vec3 d0 = ds * la + omega.cross(la) + (lb - la) + dc;
      const Vec3 rlb = pose.rotation * lb;
      const Vec3 d1 = ds * rlb + pose.scale * omega.cross(rlb) + pose.scale * (pose.rotation * (lb - la)) + dc;
      const Vec3 p1 = p0 + handle * d0, p2 = p3 - handle * d1;
      for (int k = 1; k + 1 < kDeviationSamples; ++k) {
        const double t = k / (kDeviationSamples - 1.0);
        worst = std::max(worst, (bezier(p0, p1, p2, p3, t) - point_in(pose, frames[static_cast<size_t>(k)], pa, pb, t)).norm());
      }
      tr.p1[v] = p1 + off1;
      tr.p2[v] = p2 + off2;
    }
    chunk_max[c] = worst;
  });
  RigidFit fit;
  fit.pose = pose;
  for (double m : chunk_max) fit.max_deviation = std::max(fit.max_deviation, m);
  if (n > 0) {
    Vec3 lo = mesh.pos_a[0], hi = lo;
    for (size_t v = 0; v < n; ++v) {
      lo = lo.cwiseMin(mesh.pos_a[v]).cwiseMin(mesh.pos_b[v]);
      hi = hi.cwiseMax(mesh.pos_a[v]).cwiseMax(mesh.pos_b[v]);
    }
    const double diag = (hi - lo).norm();
    fit.relative_deviation = diag > 0.0 ? fit.max_deviation / diag : 0.0;
  }
  return fit;
}

nlohmann::json interpolation_to_json(const InterpolationOptions& opt, const RigidFit* fit) {
  nlohmann::json j = {{"mode", interpolation_name(opt.mode)}};
  if (opt.mode == Interpolation::kLinear || !fit) return j;
  j["scale_fitted"] = opt.scale;
  j["features"] = fit->pose.features;
  j["rotation_deg"] = fit->pose.angle_deg();
  j["scale"] = fit->pose.scale;
  j["rms_residual"] = fit->pose.rms_residual;
  if (opt.mode != Interpolation::kRigid) return j;
  j["bezier_max_deviation"] = fit->max_deviation;
  j["bezier_relative_deviation"] = fit->relative_deviation;
  return j;
}

}  // namespace polymorph::morph
