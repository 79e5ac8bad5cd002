// As-rigid-as-possible interpolation (morph/arap.h): per-face polar maps, the branch walk over
// neighbouring rotations, one factorization, a solve per key.

#include "polymorph/morph/arap.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <mutex>
#include <numeric>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <Eigen/SparseCholesky>

#include "polymorph/core/error.h"
#include "polymorph/core/parallel.h"

namespace polymorph::morph {
namespace {

constexpr double kPi = 3.14159265358979323846;

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Rotation vector of a rotation matrix, angle in [0, pi].
Vec3 log_rotation(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

// The representative of the same rotation as v (v + 2 pi k v/|v|, k in {-1, 0, 1}) closest to `near`.
Vec3 closest_branch(const Vec3& v, const Vec3& near) {
  const double angle = v.norm();
  if (angle < 1e-12) {
    // The identity: its other branches are 2 pi about any axis, closer than 0 when |near| > pi.
    const double n = near.norm();
    return n > kPi ? Vec3(near * (2.0 * kPi / n)) : v;
  }
  const Vec3 axis = v / angle;
  Vec3 best = v;
  double best_d = (v - near).squaredNorm();
  for (double k : {-1.0, 1.0}) {
    const Vec3 c = v + 2.0 * kPi * k * axis;
    const double d = (c - near).squaredNorm();
    if (d < best_d) best = c, best_d = d;
  }
  return best;
}

// J = R S with R a rotation and S = V diag(sigma) V^T symmetric (sigma_3 negative when det J < 0:
// then returns true). GCC 12 warns that the SVD's singular values may be uninitialized; they are not.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
bool polar(const Eigen::Matrix3d& j, Eigen::Matrix3d& r, Eigen::Matrix3d& axes, Vec3& values) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(j, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  const bool flip = (u * v.transpose()).determinant() < 0.0;
  const Vec3 sign(1.0, 1.0, flip ? -1.0 : 1.0);
  const Vec3 sigma = svd.singularValues();
  r = u * sign.asDiagonal() * v.transpose();
  axes = v;
  values = sigma.cwiseProduct(sign);
  return flip;
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

// The metric of springs on a face's three edges with one weight w, as (w11, w12, w22) over the
// residuals r1, r2 of its two edges from corner 0: w (|r1|^2 + |r2|^2 + |r2 - r1|^2). The weight is
// (twice the area on A + on B) / (the squared edge lengths on A + on B): scale-free, so a face
// counts by its shape, not its size. (Measured against the deformation-gradient metric, area
// (E^T E)^-1 on both shapes, on spot -> blub: that one keeps slivers from turning over near
// the ends but loses a fifth of the volume halfway, 0.78 against 0.97 for the springs.)
Vec3 spring_metric(double twice_area, double squared_edges) {
  const double w = squared_edges > 0.0 ? twice_area / squared_edges : 0.0;
  return Vec3(2.0 * w, -w, 2.0 * w);
}

// Edges of a face as (from, to) corner pairs.
constexpr int kEdge[3][2] = {{0, 1}, {1, 2}, {2, 0}};

// Branch walk: breadth-first over faces sharing an edge, from the face turning least; each face
// takes the branch of its rotation closest to the face it was reached from. A flat face (no
// rotation of its own) takes its neighbour's rotation and stretch.
void walk_branches(const std::vector<std::array<int, 3>>& faces, size_t n, const std::vector<char>& degenerate,
                 std::vector<Vec3>& r_local, std::vector<Eigen::Matrix3d>& axes, std::vector<Vec3>& values) {
  const size_t nf = faces.size();
  std::vector<std::array<std::int64_t, 2>> edge_face;  // (edge key, face)
  edge_face.reserve(3 * nf);
  for (size_t f = 0; f < nf; ++f)
    for (const auto& e : kEdge) {
      const auto i = static_cast<std::int64_t>(faces[f][static_cast<size_t>(e[0])]);
      const auto j = static_cast<std::int64_t>(faces[f][static_cast<size_t>(e[1])]);
      edge_face.push_back({std::min(i, j) * static_cast<std::int64_t>(n) + std::max(i, j), static_cast<std::int64_t>(f)});
    }
  std::sort(edge_face.begin(), edge_face.end());
  std::vector<std::vector<int>> nbr(nf);
  for (size_t i = 0; i + 1 < edge_face.size();) {
    size_t j = i + 1;
    while (j < edge_face.size() && edge_face[j][0] == edge_face[i][0]) ++j;
    for (size_t x = i; x < j; ++x)
      for (size_t y = i; y < j; ++y)
        if (x != y) nbr[static_cast<size_t>(edge_face[x][1])].push_back(static_cast<int>(edge_face[y][1]));
    i = j;
  }
  std::vector<char> seen(nf, 0);
  std::vector<size_t> order(nf);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t x, size_t y) {
    if (degenerate[x] != degenerate[y]) return degenerate[x] < degenerate[y];
    return r_local[x].squaredNorm() < r_local[y].squaredNorm();
  });
  std::deque<size_t> queue;
  for (size_t start : order) {
    if (seen[start]) continue;
    seen[start] = 1;
    queue.push_back(start);
    while (!queue.empty()) {
      const size_t f = queue.front();
      queue.pop_front();
      for (int g : nbr[f]) {
        const auto gi = static_cast<size_t>(g);
        if (seen[gi]) continue;
        seen[gi] = 1;
        // A flat face has no rotation of its own: it takes its neighbour's.
        r_local[gi] = degenerate[gi] ? r_local[f] : closest_branch(r_local[gi], r_local[f]);
        if (degenerate[gi]) axes[gi] = axes[f], values[gi] = values[f];
        queue.push_back(gi);
      }
    }
  }
}

}  // namespace

// The least-squares system with some vertices fixed: each vertex's unknown (-1 when fixed) and
// the factored matrix.
struct System {
  std::vector<int> free_index;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
};

struct ArapInterpolator::Impl {
  size_t n = 0;
  std::vector<std::array<int, 3>> faces;
  std::vector<Vec3> pos_a;
  // per face: local rotation vector (relative to the pose), stretch, metric
  std::vector<Vec3> r_local;
  std::vector<Eigen::Matrix3d> stretch_axes;  // S = V diag(sigma) V^T
  std::vector<Vec3> stretch_values;
  // The stretch at parameter t: V diag(sigma_i^t) V^T (each principal stretch geometrically, so
  // a face's area and volume change by det(S)^t), or linearly when a sigma is not positive.
  Eigen::Matrix3d stretch_at(size_t f, double t) const {
    const Vec3& sg = stretch_values[f];
    Vec3 st;
    if (!(sg.minCoeff() > 0.0)) st = Vec3::Constant(1.0 - t) + t * sg;
    else st = Vec3(std::pow(sg(0), t), std::pow(sg(1), t), std::pow(sg(2), t));
    return stretch_axes[f] * st.asDiagonal() * stretch_axes[f].transpose();
  }
  // per face: W = (w11, w12, w22), the metric of the residual of its two edges from corner 0
  // (spring_metric).
  std::vector<Vec3> metric;
  Eigen::Matrix3d stiffness(size_t f) const {
    const Vec3& w = metric[f];
    Eigen::Matrix3d k;
    k << w(0) + 2.0 * w(1) + w(2), -(w(0) + w(1)), -(w(1) + w(2)),
         -(w(0) + w(1)), w(0), w(1),
         -(w(1) + w(2)), w(1), w(2);
    return k;
  }
  Vec3 r_pose = Vec3::Zero();
  std::vector<int> held;  // the features
  std::vector<Vec3> vertex_rotation;
  System free_system;  // one vertex pinned: the shape alone, placed by its centroid afterwards
  mutable System held_system;  // the features held, factored on the first solve that needs it
  mutable std::once_flag held_factored;
  int threads = 1;
  mutable ArapStats stats;

  void factor(System& sys, const std::vector<int>& fixed) const;
  // Positions at the per-vertex parameters `param` with the fixed vertices of `sys` at x (the
  // others are overwritten).
  void solve(const System& sys, const std::vector<double>& param, std::vector<Vec3>& x) const;
};

void ArapInterpolator::Impl::factor(System& sys, const std::vector<int>& fixed) const {
  sys.free_index.assign(n, 0);
  for (int v : fixed) sys.free_index[static_cast<size_t>(v)] = -1;
  int n_free = 0;
  for (size_t v = 0; v < n; ++v) sys.free_index[v] = sys.free_index[v] == 0 ? n_free++ : -1;
  // sum over faces of K_f = B^T W_f B (B: the two edges from corner 0), over the free vertices
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(9 * faces.size());
  for (size_t f = 0; f < faces.size(); ++f) {
    const Eigen::Matrix3d k = stiffness(f);
    for (int c = 0; c < 3; ++c) {
      const int i = sys.free_index[static_cast<size_t>(faces[f][static_cast<size_t>(c)])];
      if (i < 0) continue;
      for (int e = 0; e < 3; ++e) {
        const int j = sys.free_index[static_cast<size_t>(faces[f][static_cast<size_t>(e)])];
        if (j >= 0) trip.emplace_back(i, j, k(c, e));
      }
    }
  }
  Eigen::SparseMatrix<double> lap(n_free, n_free);
  lap.setFromTriplets(trip.begin(), trip.end());
  trip = {};
  if (n_free == 0) return;
  sys.solver.compute(lap);
  if (sys.solver.info() != Eigen::Success)
    throw Error(ErrorCode::kInternal, "arap interpolation: the system could not be factored (a part of the merged mesh without a fixed vertex?)",
                {{"vertices", n}, {"fixed", fixed.size()}});
}

void ArapInterpolator::Impl::solve(const System& sys, const std::vector<double>& param, std::vector<Vec3>& x) const {
  const auto n_free = static_cast<Eigen::Index>(sys.solver.rows());
  if (n_free == 0) return;
  Eigen::MatrixX3d rhs = Eigen::MatrixX3d::Zero(n_free, 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    const auto& t = faces[f];
    const double tf = (param[static_cast<size_t>(t[0])] + param[static_cast<size_t>(t[1])] + param[static_cast<size_t>(t[2])]) / 3.0;
    const Eigen::Matrix3d jt = rotation_of(tf * r_pose) * rotation_of(tf * r_local[f]) *
                               stretch_at(f, tf);
    // B^T W g with g = J(t) times A's two edges from corner 0; fixed corners move to the right.
    const Vec3& w = metric[f];
    const Vec3& a0 = pos_a[static_cast<size_t>(t[0])];
    const Vec3 g1 = jt * (pos_a[static_cast<size_t>(t[1])] - a0), g2 = jt * (pos_a[static_cast<size_t>(t[2])] - a0);
    const Vec3 h1 = w(0) * g1 + w(1) * g2, h2 = w(1) * g1 + w(2) * g2;
    const Vec3 h[3] = {-(h1 + h2), h1, h2};
    const Eigen::Matrix3d k = stiffness(f);
    for (int c = 0; c < 3; ++c) {
      const int i = sys.free_index[static_cast<size_t>(t[static_cast<size_t>(c)])];
      if (i < 0) continue;
      Vec3 r = h[c];
      for (int e = 0; e < 3; ++e)
        if (sys.free_index[static_cast<size_t>(t[static_cast<size_t>(e)])] < 0) r -= k(c, e) * x[static_cast<size_t>(t[static_cast<size_t>(e)])];
      rhs.row(i) += r.transpose();
    }
  }
  const Eigen::MatrixX3d sol = sys.solver.solve(rhs);
  for (size_t v = 0; v < n; ++v)
    if (sys.free_index[v] >= 0) x[v] = sol.row(sys.free_index[v]).transpose();
}

ArapInterpolator::ArapInterpolator(const MergedMesh& mesh, const std::vector<int>& held, const RigidPose& pose, int threads)
    : impl_(std::make_unique<Impl>()) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& d = *impl_;
  d.n = mesh.n_vertices();
  d.faces = mesh.faces;
  d.pos_a = mesh.pos_a;
  d.threads = std::max(1, threads);
  const size_t nf = mesh.n_faces();
  if (d.n == 0 || nf == 0) throw Error(ErrorCode::kInvalidArgument, "arap interpolation: the merged mesh is empty");
  if (mesh.pos_b.size() != d.n)
    throw Error(ErrorCode::kInvalidArgument, "arap interpolation: " + std::to_string(mesh.pos_b.size()) + " positions on B for " +
                                                 std::to_string(d.n) + " vertices");
  for (size_t f = 0; f < nf; ++f)
    for (int v : mesh.faces[f])
      if (v < 0 || static_cast<size_t>(v) >= d.n)
        throw Error(ErrorCode::kInvalidArgument, "arap interpolation: face " + std::to_string(f) + " has vertex " + std::to_string(v));
  std::vector<char> is_held(d.n, 0);
  for (int v : held) {
    if (v < 0) continue;
    if (static_cast<size_t>(v) >= d.n)
      throw Error(ErrorCode::kInvalidArgument, "arap interpolation: held vertex " + std::to_string(v) + " of " + std::to_string(d.n));
    if (!is_held[static_cast<size_t>(v)]) d.held.push_back(v);
    is_held[static_cast<size_t>(v)] = 1;
  }

  // Per face: J = [eB1 eB2 nB'] [eA1 eA2 nA']^-1, n' = n / sqrt|n|, then J = R S.
  const Eigen::Matrix3d pose_r = pose.rotation;
  d.r_pose = log_rotation(pose_r);
  d.r_local.assign(nf, Vec3::Zero());
  d.stretch_axes.assign(nf, Eigen::Matrix3d::Identity());
  d.stretch_values.assign(nf, Vec3::Constant(pose.scale));
  d.metric.assign(nf, Vec3::Zero());
  std::vector<char> degenerate(nf, 0), reflected(nf, 0);
  std::vector<double> area(nf, 0.0);
  parallel::for_each_index((nf + 4095) / 4096, d.threads, [&](size_t c) {
    for (size_t f = c * 4096; f < std::min(nf, (c + 1) * 4096); ++f) {
      const auto& t = mesh.faces[f];
      const Vec3 &a0 = mesh.pos_a[static_cast<size_t>(t[0])], &b0 = mesh.pos_b[static_cast<size_t>(t[0])];
      const Vec3 ea1 = mesh.pos_a[static_cast<size_t>(t[1])] - a0, ea2 = mesh.pos_a[static_cast<size_t>(t[2])] - a0;
      const Vec3 eb1 = mesh.pos_b[static_cast<size_t>(t[1])] - b0, eb2 = mesh.pos_b[static_cast<size_t>(t[2])] - b0;
      const Vec3 na = ea1.cross(ea2), nb = eb1.cross(eb2);
      const double la = na.norm(), lb = nb.norm();
      const double sq_a = ea1.squaredNorm() + ea2.squaredNorm() + (ea2 - ea1).squaredNorm();
      area[f] = 0.25 * (la + lb);
      const double sq_b = eb1.squaredNorm() + eb2.squaredNorm() + (eb2 - eb1).squaredNorm();
      d.metric[f] = spring_metric(la + lb, sq_a + sq_b);
      if (!(la > 1e-12 * sq_a) || !(sq_a > 0.0)) {
        degenerate[f] = 1;  // no map from a flat triangle: the pose's, with the floor weight
        continue;
      }
      Eigen::Matrix3d ma, mb;
      ma << ea1, ea2, na / std::sqrt(la);
      mb << eb1, eb2, (lb > 0.0 ? Vec3(nb / std::sqrt(lb)) : Vec3::Zero());
      const Eigen::Matrix3d j = mb * ma.inverse();
      Eigen::Matrix3d r;
      reflected[f] = polar(j, r, d.stretch_axes[f], d.stretch_values[f]) ? 1 : 0;
      d.r_local[f] = log_rotation(pose_r.transpose() * r);
    }
  });
  // A floor of 1e-6 of the median trace on every face keeps faces that are flat on both shapes
  // (no metric of their own) in the system.
  {
    std::vector<double> tr(nf);
    for (size_t f = 0; f < nf; ++f) tr[f] = d.metric[f](0) + d.metric[f](2);
    auto mid = tr.begin() + static_cast<std::ptrdiff_t>(tr.size() / 2);
    std::nth_element(tr.begin(), mid, tr.end());
    const double floor = std::max(1e-6 * *mid, 1e-300);
    for (size_t f = 0; f < nf; ++f) d.metric[f] += Vec3(floor, 0.5 * floor, floor);
  }

  walk_branches(mesh.faces, d.n, degenerate, d.r_local, d.stretch_axes, d.stretch_values);
  // Per vertex: the area-weighted mean of its faces' local rotations, composed with the pose's
  // and put on the branch next to their sum (for normals).
  {
    std::vector<Vec3> sum(d.n, Vec3::Zero());
    std::vector<double> wsum(d.n, 0.0);
    for (size_t f = 0; f < nf; ++f)
      for (int v : mesh.faces[f]) {
        sum[static_cast<size_t>(v)] += (area[f] + 1e-300) * d.r_local[f];
        wsum[static_cast<size_t>(v)] += area[f] + 1e-300;
      }
    d.vertex_rotation.assign(d.n, Vec3::Zero());
    for (size_t v = 0; v < d.n; ++v) {
      const Vec3 local = wsum[v] > 0.0 ? Vec3(sum[v] / wsum[v]) : Vec3::Zero();
      const Vec3 r = log_rotation(rotation_of(d.r_pose) * rotation_of(local));
      d.vertex_rotation[v] = closest_branch(r, d.r_pose + local);
    }
  }
  for (size_t f = 0; f < nf; ++f) {
    d.stats.degenerate_faces += degenerate[f] ? 1 : 0;
    d.stats.reflected_faces += reflected[f] ? 1 : 0;
    d.stats.max_local_angle_deg = std::max(d.stats.max_local_angle_deg, d.r_local[f].norm() * 180.0 / kPi);
  }
  d.stats.vertices = d.n;
  d.stats.faces = nf;
  d.stats.held = d.held.size();
  d.stats.setup_ms = ms_since(t0);

  // The shape's system: one vertex pinned (the translation is set afterwards).
  const auto t1 = std::chrono::steady_clock::now();
  d.factor(d.free_system, {0});
  d.stats.factor_ms = ms_since(t1);
}

ArapInterpolator::~ArapInterpolator() = default;

const ArapStats& ArapInterpolator::stats() const { return impl_->stats; }

const std::vector<Vec3>& ArapInterpolator::local_rotations() const { return impl_->r_local; }

Keyframes ArapInterpolator::solve(const MergedMesh& mesh, const Trajectories& paths, int keys) const {
  const Impl& d = *impl_;
  if (keys < 2) throw Error(ErrorCode::kInvalidArgument, "arap interpolation: keyframes must be >= 2, got " + std::to_string(keys));
  if (mesh.n_vertices() != d.n || paths.size() != d.n || mesh.faces.size() != d.faces.size())
    throw Error(ErrorCode::kInvalidArgument, "arap interpolation: the mesh or trajectories differ from the one prepared (" +
                                                 std::to_string(paths.size()) + " trajectories, " + std::to_string(d.n) + " vertices)");
  Keyframes out;
  out.keys.resize(static_cast<size_t>(keys));
  out.rotation = d.vertex_rotation;
  auto to_float = [&](const std::vector<Vec3>& p, std::vector<Eigen::Vector3f>& k) {
    k.resize(d.n);
    for (size_t v = 0; v < d.n; ++v) k[v] = p[v].cast<float>();
  };
  to_float(mesh.pos_a, out.keys.front());
  to_float(mesh.pos_b, out.keys.back());
  // Features whose path is not the straight line (a user tangent) are held on the shape's own
  // path plus that offset; without any, the shape alone is the answer.
  double diag = 0.0;
  {
    Vec3 lo = mesh.pos_a[0], hi = lo;
    for (size_t v = 0; v < d.n; ++v) lo = lo.cwiseMin(mesh.pos_a[v]).cwiseMin(mesh.pos_b[v]), hi = hi.cwiseMax(mesh.pos_a[v]).cwiseMax(mesh.pos_b[v]);
    diag = (hi - lo).norm();
  }
  bool offsets = false;
  for (int h : d.held) {
    const auto v = static_cast<size_t>(h);
    const Vec3 o1 = paths.p1[v] - (2.0 * paths.p0[v] + paths.p3[v]) / 3.0, o2 = paths.p2[v] - (paths.p0[v] + 2.0 * paths.p3[v]) / 3.0;
    if (o1.norm() > 1e-12 * diag || o2.norm() > 1e-12 * diag) offsets = true;
  }
  if (offsets)
    std::call_once(d.held_factored, [&d] {
      const auto t = std::chrono::steady_clock::now();
      d.factor(d.held_system, d.held);
      d.stats.factor_ms += ms_since(t);
    });
  const int inner = keys - 2;
  const auto t0 = std::chrono::steady_clock::now();
  // Keys in parallel (each solve is independent; the factorizations are only read).
  parallel::for_each_index(static_cast<size_t>(std::max(inner, 0)), d.threads, [&](size_t i) {
    const int k = static_cast<int>(i) + 1;
    const double time = static_cast<double>(k) / (keys - 1);
    std::vector<double> param(d.n);
    for (size_t v = 0; v < d.n; ++v) param[v] = paths.parameter(v, time);
    std::vector<Vec3> x(d.n, Vec3::Zero());
    d.solve(d.free_system, param, x);
    // Placed so its centroid follows the straight blend's.
    Vec3 want = Vec3::Zero(), have = Vec3::Zero();
    for (size_t v = 0; v < d.n; ++v) {
      want += (1.0 - param[v]) * paths.p0[v] + param[v] * paths.p3[v];
      have += x[v];
    }
    const Vec3 shift = (want - have) / static_cast<double>(d.n);
    for (Vec3& p : x) p += shift;
    if (offsets) {
      for (int h : d.held) {
        const auto v = static_cast<size_t>(h);
        x[v] += paths.point(v, param[v]) - ((1.0 - param[v]) * paths.p0[v] + param[v] * paths.p3[v]);
      }
      d.solve(d.held_system, param, x);
    }
    to_float(x, out.keys[static_cast<size_t>(k)]);
  });
  d.stats.keys_solved = std::max(inner, 0);
  d.stats.solve_ms_per_key = inner > 0 ? ms_since(t0) * std::min(d.threads, inner) / inner : 0.0;
  d.stats.tangent_solves = offsets;
  return out;
}

nlohmann::json to_json(const ArapStats& s) {
  return {{"vertices", s.vertices},
          {"faces", s.faces},
          {"held", s.held},
          {"degenerate_faces", s.degenerate_faces},
          {"reflected_faces", s.reflected_faces},
          {"max_local_angle_deg", s.max_local_angle_deg},
          {"ms", {{"setup", s.setup_ms}, {"factor", s.factor_ms}, {"solve_per_key", s.solve_ms_per_key}}},
          {"keys", s.keys_solved},
          {"tangent_solves", s.tangent_solves}};
}

}  // namespace polymorph::morph
