// Similarity fits, principal frames, surface samples and symmetric ICP (similarity.h).

#include "similarity.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "polymorph/core/parallel.h"

namespace polymorph::correspond {

Similarity Similarity::inverse() const {
  Similarity inv;
  inv.rotation = rotation.transpose();
  inv.scale = 1.0 / scale;
  inv.translation = -inv.scale * (inv.rotation * translation);
  return inv;
}

std::optional<Similarity> fit_similarity(const std::vector<Vec3>& src, const std::vector<Vec3>& dst,
                                         const std::vector<double>& weights, bool with_scale) {
  const size_t n = std::min(src.size(), dst.size());
  if (n < 3) return std::nullopt;
  auto w = [&](size_t i) { return weights.empty() ? 1.0 : weights[i]; };
  double sw = 0.0;
  Vec3 cs = Vec3::Zero(), cd = Vec3::Zero();
  for (size_t i = 0; i < n; ++i) {
    sw += w(i);
    cs += w(i) * src[i];
    cd += w(i) * dst[i];
  }
  if (!(sw > 0.0)) return std::nullopt;
  cs /= sw;
  cd /= sw;
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero(), cov_s = Eigen::Matrix3d::Zero(), cov_d = Eigen::Matrix3d::Zero();
  double var_s = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const Vec3 ds = src[i] - cs, dd = dst[i] - cd;
    h += w(i) * dd * ds.transpose();
    cov_s += w(i) * ds * ds.transpose();
    cov_d += w(i) * dd * dd.transpose();
    var_s += w(i) * ds.squaredNorm();
  }
  // Collinear (or coincident) points on either side leave a rotation about their line free.
  auto flat = [](const Eigen::Matrix3d& c) {
    const Vec3 ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c, Eigen::EigenvaluesOnly).eigenvalues();
    return !(ev[1] > 1e-12 * std::max(ev[2], 1e-300)) || !(ev[2] > 0.0);
  };
  if (flat(cov_s) || flat(cov_d)) return std::nullopt;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 d(1.0, 1.0, (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0);
  Similarity t;
  t.rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  if (with_scale) t.scale = svd.singularValues().dot(d) / var_s;
  if (!(t.scale > 0.0) || !std::isfinite(t.scale)) t.scale = 1.0;
  t.translation = cd - t.scale * (t.rotation * cs);
  return t;
}

PrincipalFrame principal_frame(const SurfaceMesh& mesh) {
  // Exact moments of the triangles: E[x x^T] over a triangle = (sum v v^T + 9 m m^T) / 12.
  PrincipalFrame f;
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < mesh.n_faces(); ++i) {
    const auto vs = mesh.vertices(Face(static_cast<int>(i)));
    const Vec3 &p0 = mesh.position(vs[0]), &p1 = mesh.position(vs[1]), &p2 = mesh.position(vs[2]);
    const double area = 0.5 * (p1 - p0).cross(p2 - p0).norm();
    const Vec3 m = (p0 + p1 + p2) / 3.0;
    f.area += area;
    f.centroid += area * m;
    second += area / 12.0 * (p0 * p0.transpose() + p1 * p1.transpose() + p2 * p2.transpose() + 9.0 * m * m.transpose());
  }
  if (!(f.area > 0.0)) return f;
  f.centroid /= f.area;
  const Eigen::Matrix3d cov = second / f.area - f.centroid * f.centroid.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  // Eigen sorts ascending; largest first here.
  for (int k = 0; k < 3; ++k) {
    f.axes.col(k) = es.eigenvectors().col(2 - k);
    f.variances[k] = es.eigenvalues()[2 - k];
  }
  if (f.axes.determinant() < 0.0) f.axes.col(2) = -f.axes.col(2);
  return f;
}

SurfaceSamples sample_surface(const SurfaceMesh& mesh, int count, std::uint32_t seed) {
  SurfaceSamples s;
  const size_t nf = mesh.n_faces();
  if (nf == 0 || count <= 0) return s;
  std::vector<double> cdf(nf);
  double total = 0.0;
  for (size_t i = 0; i < nf; ++i) {
    total += mesh.face_area(Face(static_cast<int>(i)));
    cdf[i] = total;
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  s.points.reserve(static_cast<size_t>(count));
  s.normals.reserve(static_cast<size_t>(count));
  for (int k = 0; k < count; ++k) {
    // Stratified over the area: one sample per equal slice, so the spread does not depend on luck.
    const double x = (k + u(rng)) / count * total;
    const size_t f = static_cast<size_t>(std::lower_bound(cdf.begin(), cdf.end(), x) - cdf.begin());
    const Face face(static_cast<int>(std::min(f, nf - 1)));
    const auto vs = mesh.vertices(face);
    double r1 = u(rng), r2 = u(rng);
    if (r1 + r2 > 1.0) r1 = 1.0 - r1, r2 = 1.0 - r2;
    s.points.push_back((1.0 - r1 - r2) * mesh.position(vs[0]) + r1 * mesh.position(vs[1]) + r2 * mesh.position(vs[2]));
    s.normals.push_back(mesh.face_normal(face));
  }
  return s;
}

namespace {

// One direction of the matching: every sample of `from` mapped by t, matched to the closest
// point of `onto`; the worst 10% (by distance) are dropped. Appends (A point, B point) pairs,
// weighted by how well the normals agree; sq sums the squared distances in `onto`'s units.
struct Matches {
  std::vector<Vec3> src, dst;
  std::vector<double> w;
  double sq = 0.0, dots = 0.0;
  size_t kept = 0;
};

void match_side(const SurfaceSamples& from, const SampleCloud& onto, const Similarity& t, bool forward, int threads,
                Matches& out) {
  const size_t n = from.points.size();
  std::vector<int> hit(n, -1);
  std::vector<double> d2(n, 0.0), dots(n, -1.0);
  parallel::for_each_index((n + 255) / 256, threads, [&](size_t c) {
    for (size_t i = c * 256; i < std::min(n, (c + 1) * 256); ++i) {
      hit[i] = onto.tree.nearest(t.apply(from.points[i]), &d2[i]);
      if (hit[i] >= 0) dots[i] = onto.samples.normals[static_cast<size_t>(hit[i])].dot(t.rotation * from.normals[i]);
    }
  });
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  const size_t keep = n - n / 10;
  std::nth_element(order.begin(), order.begin() + static_cast<long>(std::min(keep, n - 1)), order.end(),
                   [&](size_t x, size_t y) { return d2[x] < d2[y]; });
  for (size_t k = 0; k < keep; ++k) {
    const size_t i = order[k];
    if (hit[i] < 0) continue;
    const Vec3& q = onto.samples.points[static_cast<size_t>(hit[i])];
    // Facing samples count fully; samples matched to a surface facing away count a little.
    const double w = 0.1 + 0.9 * std::max(0.0, dots[i]);
    // Pairs are (A point, B point): backward, `from` is B and the match is on A.
    out.src.push_back(forward ? from.points[i] : q);
    out.dst.push_back(forward ? q : from.points[i]);
    out.w.push_back(w);
    out.sq += d2[i];
    out.dots += dots[i];
    ++out.kept;
  }
}

}  // namespace

IcpFit symmetric_icp(const IcpProblem& pr, const Similarity& start) {
  IcpFit fit;
  fit.transform = start;
  const double n_samples = static_cast<double>(pr.a->points.size() + pr.b->points.size());
  Matches m;
  for (int it = 0; it < pr.iterations; ++it) {
    m = Matches{};
    const Similarity t = fit.transform;
    match_side(*pr.a, *pr.cloud_b, t, true, pr.threads, m);
    const Similarity inv = t.inverse();
    Matches back;
    match_side(*pr.b, *pr.cloud_a, inv, false, pr.threads, back);
    // B -> A distances are in A's units; B's units are scale times larger.
    const double sq_b = back.sq * t.scale * t.scale;
    m.src.insert(m.src.end(), back.src.begin(), back.src.end());
    m.dst.insert(m.dst.end(), back.dst.begin(), back.dst.end());
    m.w.insert(m.w.end(), back.w.begin(), back.w.end());
    const double pw = pr.pair_weight * n_samples / std::max<size_t>(1, pr.pair_a.size());
    for (size_t k = 0; k < pr.pair_a.size(); ++k) {
      m.src.push_back(pr.pair_a[k]);
      m.dst.push_back(pr.pair_b[k]);
      m.w.push_back(pw);
    }
    const size_t kept = m.kept + back.kept;
    fit.rms = kept ? std::sqrt((m.sq + sq_b) / static_cast<double>(kept)) / pr.diag_b : 1.0;
    fit.normal_agreement = kept ? (m.dots + back.dots) / static_cast<double>(kept) : -1.0;
    fit.iterations = it + 1;
    const auto next = fit_similarity(m.src, m.dst, m.w, true);
    if (!next) break;
    const double move = (next->rotation - t.rotation).norm() + std::abs(next->scale / t.scale - 1.0) +
                        (next->translation - t.translation).norm() / pr.diag_b;
    fit.transform = *next;
    if (move < 1e-3) break;  // 0.06 degrees, 0.1% of the scale and of the diagonal
  }
  fit.score = fit.rms + 0.05 * (1.0 - fit.normal_agreement);
  return fit;
}

}  // namespace polymorph::correspond
