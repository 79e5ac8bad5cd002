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
  // Sums on plain doubles (this runs for every ICP round over every match).
  double sw = 0.0, cs[3] = {0, 0, 0}, cd[3] = {0, 0, 0};
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    sw += w;
    for (int k = 0; k < 3; ++k) cs[k] += w * src[i][k], cd[k] += w * dst[i][k];
  }
  if (!(sw > 0.0)) return std::nullopt;
  for (int k = 0; k < 3; ++k) cs[k] /= sw, cd[k] /= sw;
  double h[9] = {}, ss[9] = {}, sd[9] = {}, var_s = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double w = weights.empty() ? 1.0 : weights[i];
    const double ds[3] = {src[i][0] - cs[0], src[i][1] - cs[1], src[i][2] - cs[2]};
    const double dd[3] = {dst[i][0] - cd[0], dst[i][1] - cd[1], dst[i][2] - cd[2]};
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        h[3 * r + c] += w * dd[r] * ds[c];
        ss[3 * r + c] += w * ds[r] * ds[c];
        sd[3 * r + c] += w * dd[r] * dd[c];
      }
    var_s += w * (ds[0] * ds[0] + ds[1] * ds[1] + ds[2] * ds[2]);
  }
  const Eigen::Matrix3d hm = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(h);
  const Eigen::Matrix3d cov_s = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(ss);
  const Eigen::Matrix3d cov_d = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(sd);
  // Collinear (or coincident) points on either side leave a rotation about their line free.
  auto flat = [](const Eigen::Matrix3d& c) {
    const Vec3 ev = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(c, Eigen::EigenvaluesOnly).eigenvalues();
    return !(ev[1] > 1e-12 * std::max(ev[2], 1e-300)) || !(ev[2] > 0.0);
  };
  if (flat(cov_s) || flat(cov_d)) return std::nullopt;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(hm, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 d(1.0, 1.0, (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0);
  Similarity t;
  t.rotation = svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
  if (with_scale) t.scale = svd.singularValues().dot(d) / var_s;
  if (!(t.scale > 0.0) || !std::isfinite(t.scale)) t.scale = 1.0;
  t.translation = Vec3(cd[0], cd[1], cd[2]) - t.scale * (t.rotation * Vec3(cs[0], cs[1], cs[2]));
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
  // x -> s R x + t and n -> R n on plain doubles.
  double m[9], r[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r[3 * i + j] = t.rotation(i, j), m[3 * i + j] = t.scale * t.rotation(i, j);
  const double tx = t.translation[0], ty = t.translation[1], tz = t.translation[2];
  parallel::for_each_index((n + 255) / 256, threads, [&](size_t c) {
    for (size_t i = c * 256; i < std::min(n, (c + 1) * 256); ++i) {
      const Vec3& x = from.points[i];
      const Vec3 y(m[0] * x[0] + m[1] * x[1] + m[2] * x[2] + tx, m[3] * x[0] + m[4] * x[1] + m[5] * x[2] + ty,
                   m[6] * x[0] + m[7] * x[1] + m[8] * x[2] + tz);
      hit[i] = onto.tree.nearest(y, &d2[i]);
      if (hit[i] < 0) continue;
      const Vec3& nf = from.normals[i];
      const Vec3& no = onto.samples.normals[static_cast<size_t>(hit[i])];
      dots[i] = no[0] * (r[0] * nf[0] + r[1] * nf[1] + r[2] * nf[2]) + no[1] * (r[3] * nf[0] + r[4] * nf[1] + r[5] * nf[2]) +
                no[2] * (r[6] * nf[0] + r[7] * nf[1] + r[8] * nf[2]);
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
