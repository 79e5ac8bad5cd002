// The A -> B correspondence of suggested pairs (correspondence.h): rigid stage, warp, landing.

#include "correspondence.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "polymorph/core/parallel.h"

namespace polymorph::correspond {

namespace {

// Tunables, measured on human_man -> human_woman, spot -> blub and torus -> bob
// (tests/engine/suggest_test.cpp).
constexpr double kBetaStart = 0.25;     // warp kernel width, first round (fraction of B's diagonal)
constexpr double kBetaEnd = 0.06;       // last round
constexpr double kPairLambda = 1e-6;    // picked pairs: interpolated
constexpr double kSampleLambda = 0.5;   // closest-point constraints: soft
constexpr double kFacing = 0.3;         // minimum normal agreement of a closest-point constraint
constexpr int kBackSamples = 20000;     // warped A vertices kept for the mutual check
constexpr int kDenseSamples = 10000;    // warped A vertices B's controls land on in each round
constexpr double kUnmatched = 0.1;      // distance a control without a facing match counts (fraction of B's diagonal)
constexpr double kPairPull = 0.2;       // weight of all picked pairs together in ICP, relative to the samples
constexpr int kCoarseCloud = 1500;      // surface samples per mesh the coarse ICP scan matches against
constexpr int kFineCloud = 8000;        // and the refinement
constexpr size_t kRefinedStarts = 4;    // coarse ICP starts refined
constexpr double kCloseScore = 0.15;    // refined fits within this fraction of the best go through the warp
constexpr size_t kWarpedStarts = 4;     // at most this many
constexpr double kAmbiguousAxes = 0.8;  // variance ratio above which two principal axes may swap

// Farthest-point sampling of `count` vertices by Euclidean distance (deterministic: starts at the
// vertex farthest from the mean).
std::vector<Vertex> euclidean_fps(const SurfaceMesh& m, int count) {
  const size_t n = m.n_vertices();
  std::vector<Vertex> out;
  if (n == 0 || count <= 0) return out;
  std::vector<double> xyz(3 * n);
  double mean[3] = {0, 0, 0};
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) {
      xyz[3 * i + static_cast<size_t>(k)] = m.positions()[i][k];
      mean[k] += m.positions()[i][k] / static_cast<double>(n);
    }
  auto dist2 = [&](size_t i, const double* q) {
    const double* p = &xyz[3 * i];
    return (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]);
  };
  std::vector<double> d(n);
  for (size_t i = 0; i < n; ++i) d[i] = m.is_isolated(Vertex(static_cast<int>(i))) ? -1.0 : dist2(i, mean);
  for (int k = 0; k < count && k < static_cast<int>(n); ++k) {
    const size_t best = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
    if (!(d[best] > 0.0) && k > 0) break;
    out.push_back(Vertex(static_cast<int>(best)));
    const double q[3] = {xyz[3 * best], xyz[3 * best + 1], xyz[3 * best + 2]};
    for (size_t i = 0; i < n; ++i)
      if (d[i] >= 0.0) d[i] = k == 0 ? dist2(i, q) : std::min(d[i], dist2(i, q));
  }
  return out;
}

// The vertex of B nearest to p on face f: the nearest corner, then downhill over neighbours.
Vertex snap(const SurfaceMesh& m, int f, const Vec3& p) {
  Vertex best;
  double bd = std::numeric_limits<double>::infinity();
  for (Vertex v : m.vertices(Face(f))) {
    const double d = (m.position(v) - p).squaredNorm();
    if (d < bd) bd = d, best = v;
  }
  for (bool moved = true; moved;) {
    moved = false;
    for (Vertex w : m.neighbors(best)) {
      const double d = (m.position(w) - p).squaredNorm();
      if (d < bd) bd = d, best = w, moved = true;
    }
  }
  return best;
}

// Start rotations (A's principal frame onto B's): the sign flips that keep a proper rotation,
// for the axis order by variance and, where two consecutive axes of either mesh have nearly
// equal variances (their order means nothing), for the orders that swap such axes.
std::vector<Eigen::Matrix3d> start_rotations(const PrincipalFrame& fa, const PrincipalFrame& fb) {
  bool close[2];
  for (int k = 0; k < 2; ++k)
    close[k] = fa.variances[k + 1] > kAmbiguousAxes * fa.variances[k] || fb.variances[k + 1] > kAmbiguousAxes * fb.variances[k];
  // An order is allowed when every axis it moves stays within its run of close axes.
  auto allowed = [&](const std::array<int, 3>& perm) {
    for (int k = 0; k < 3; ++k) {
      const int lo = std::min(k, perm[static_cast<size_t>(k)]), hi = std::max(k, perm[static_cast<size_t>(k)]);
      for (int j = lo; j < hi; ++j)
        if (!close[j]) return false;
    }
    return true;
  };
  std::array<int, 3> perm{0, 1, 2};
  std::vector<Eigen::Matrix3d> out;
  do {
    if (!allowed(perm)) continue;
    for (int s = 0; s < 8; ++s) {
      Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
      for (int k = 0; k < 3; ++k) p(perm[static_cast<size_t>(k)], k) = (s >> k & 1) ? -1.0 : 1.0;
      const Eigen::Matrix3d r = fb.axes * p * fa.axes.transpose();
      if (r.determinant() > 0.0) out.push_back(r);
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  return out;
}

// The pose reported for a rigid fit of A onto B: its inverse, B onto A.
Pose pose_of(const Similarity& a_onto_b, double fit) {
  const Similarity inv = a_onto_b.inverse();
  Pose p;
  p.rotation = inv.rotation;
  p.translation = inv.translation;
  p.scale = inv.scale;
  p.rotation_degrees = Eigen::AngleAxisd(inv.rotation).angle() * 180.0 / M_PI;
  p.fit = fit;
  return p;
}

double pair_rms(const Similarity& t, const std::vector<Vec3>& pa, const std::vector<Vec3>& pb) {
  if (pa.empty()) return 0.0;
  double sq = 0.0;
  for (size_t i = 0; i < pa.size(); ++i) sq += (t.apply(pa[i]) - pb[i]).squaredNorm();
  return std::sqrt(sq / static_cast<double>(pa.size()));
}

}  // namespace

std::vector<Vec3> vertex_normals(const SurfaceMesh& m) {
  std::vector<Vec3> n(m.n_vertices(), Vec3::Zero());
  for (size_t f = 0; f < m.n_faces(); ++f) {
    const auto vs = m.vertices(Face(static_cast<int>(f)));
    const Vec3 w = (m.position(vs[1]) - m.position(vs[0])).cross(m.position(vs[2]) - m.position(vs[0]));  // 2 area * normal
    for (Vertex v : vs) n[static_cast<size_t>(v.idx())] += w;
  }
  for (Vec3& x : n) {
    const double len = x.norm();
    if (len > 0.0) x /= len;
  }
  return n;
}

double bbox_diagonal(const SurfaceMesh& m) {
  if (m.n_vertices() == 0) return 1.0;
  Vec3 lo = m.positions()[0], hi = lo;
  for (const Vec3& p : m.positions()) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const double d = (hi - lo).norm();
  return d > 0.0 ? d : 1.0;
}

CorrespondenceModel::CorrespondenceModel(const SurfaceMesh& a, const SurfaceMesh& b, const std::vector<Vertex>& fa,
                                         const std::vector<Vertex>& fb, const SuggestOptions& options)
    : a_(a), b_(b), options_(options) {
  diag_a_ = bbox_diagonal(a);
  diag_b_ = bbox_diagonal(b);
  parallel::both(
      options.threads,
      [&] {
        normals_a_ = vertex_normals(a);
        controls_a_ = euclidean_fps(a, options.nonrigid_controls);
      },
      [&] {
        normals_b_ = vertex_normals(b);
        tree_b_ = TriangleTree(b);
        controls_b_ = euclidean_fps(b, options.nonrigid_controls);
      });
  const size_t stride = std::max<size_t>(1, (a.n_vertices() + kDenseSamples - 1) / kDenseSamples);
  for (size_t v = 0; v < a.n_vertices(); v += stride)
    if (!a.is_isolated(Vertex(static_cast<int>(v)))) dense_a_.push_back(Vertex(static_cast<int>(v)));
  std::vector<Vec3> pa, pb;
  for (size_t i = 0; i < fa.size(); ++i) {
    pa.push_back(a.position(fa[i]));
    pb.push_back(b.position(fb[i]));
  }
  alignment_.pairs = static_cast<int>(pa.size());
  // Every rigid candidate goes through the warp; the one whose warped A fits B best is kept
  // (between shapes of different kinds several rigid fits score alike: the warp tells them apart).
  std::vector<Fit> fits;
  for (const IcpFit& start : rigid_candidates(pa, pb)) fits.push_back(fit_nonrigid(start, pa, pb));
  std::stable_sort(fits.begin(), fits.end(), [](const Fit& x, const Fit& y) { return x.quality() < y.quality(); });
  for (size_t k = 1; k < fits.size(); ++k) alignment_.alternatives.push_back(pose_of(fits[k].rigid, fits[k].quality()));
  fit_ = std::move(fits.front());
  alignment_.fit = fit_.quality();
  alignment_.rms = fit_.rigid_rms;
  alignment_.nonrigid_rounds = fit_.rounds;
  alignment_.nonrigid_rms = fit_.forward_rms;
  build_back_map();
}

std::vector<IcpFit> CorrespondenceModel::rigid_candidates(const std::vector<Vec3>& pa, const std::vector<Vec3>& pb) {
  if (const auto t = fit_similarity(pa, pb, {}, true)) {
    alignment_.method = AlignmentMethod::kPairs;
    IcpFit f;
    f.transform = *t;
    f.rms = pair_rms(*t, pa, pb) / diag_b_;
    return {f};
  }
  // Fewer than 3 pairs (or collinear ones): principal-axes starts, coarse ICP from each, the
  // best few refined; the picked pairs (if any) pull in every round and count in the score.
  alignment_.method = AlignmentMethod::kPrincipalAxes;
  const PrincipalFrame fra = principal_frame(a_), frb = principal_frame(b_);
  const std::vector<Eigen::Matrix3d> starts = start_rotations(fra, frb);
  alignment_.candidates = static_cast<int>(starts.size());
  const double s0 = fra.area > 0.0 ? std::sqrt(frb.area / fra.area) : 1.0;
  // The coarse scan matches few samples against small clouds (far-off starts make every
  // nearest-point search wide); the refinement more against dense ones.
  const SurfaceSamples coarse_a = sample_surface(a_, std::min(300, options_.icp_samples), 11);
  const SurfaceSamples coarse_b = sample_surface(b_, std::min(300, options_.icp_samples), 12);
  SampleCloud cloud_a, cloud_b, fine_cloud_a, fine_cloud_b;
  parallel::both(
      options_.threads,
      [&] {
        cloud_a = SampleCloud(sample_surface(a_, kCoarseCloud, 31));
        fine_cloud_a = SampleCloud(sample_surface(a_, kFineCloud, 41));
      },
      [&] {
        cloud_b = SampleCloud(sample_surface(b_, kCoarseCloud, 32));
        fine_cloud_b = SampleCloud(sample_surface(b_, kFineCloud, 42));
      });
  IcpProblem pr;
  pr.a = &coarse_a;
  pr.b = &coarse_b;
  pr.cloud_a = &cloud_a;
  pr.cloud_b = &cloud_b;
  pr.pair_a = pa;
  pr.pair_b = pb;
  pr.pair_weight = pa.empty() ? 0.0 : kPairPull;
  pr.diag_b = diag_b_;
  pr.iterations = std::max(5, options_.icp_iterations / 2);
  pr.threads = options_.threads;
  auto scored = [&](IcpFit f) {
    f.score += pair_rms(f.transform, pa, pb) / diag_b_;
    return f;
  };
  std::vector<IcpFit> coarse;
  for (const Eigen::Matrix3d& r : starts) {
    Similarity s;
    s.rotation = r;
    s.scale = s0;
    s.translation = frb.centroid - s0 * (r * fra.centroid);
    coarse.push_back(scored(symmetric_icp(pr, s)));
  }
  auto by_score = [](const IcpFit& x, const IcpFit& y) { return x.score < y.score; };
  std::sort(coarse.begin(), coarse.end(), by_score);
  const SurfaceSamples fine_a = sample_surface(a_, options_.icp_samples, 21);
  const SurfaceSamples fine_b = sample_surface(b_, options_.icp_samples, 22);
  pr.a = &fine_a;
  pr.b = &fine_b;
  pr.cloud_a = &fine_cloud_a;
  pr.cloud_b = &fine_cloud_b;
  pr.iterations = options_.icp_iterations;
  std::vector<IcpFit> fine;
  for (size_t k = 0; k < std::min<size_t>(kRefinedStarts, coarse.size()); ++k) fine.push_back(scored(symmetric_icp(pr, coarse[k].transform)));
  std::sort(fine.begin(), fine.end(), by_score);
  // The fits close to the best, without repeats (starts that converged to the same pose).
  std::vector<IcpFit> out;
  for (const IcpFit& f : fine) {
    if (f.score > (1.0 + kCloseScore) * fine.front().score || out.size() >= kWarpedStarts) break;
    bool repeat = false;
    for (const IcpFit& g : out)
      repeat = repeat || (Eigen::AngleAxisd(f.transform.rotation.transpose() * g.transform.rotation).angle() < 0.1 &&
                          (f.transform.translation - g.transform.translation).norm() < 0.02 * diag_b_);
    if (!repeat) out.push_back(f);
  }
  return out;
}

CorrespondenceModel::Fit CorrespondenceModel::fit_nonrigid(const IcpFit& start, const std::vector<Vec3>& pa,
                                                           const std::vector<Vec3>& pb) const {
  Fit fit;
  fit.rigid = start.transform;
  fit.rigid_rms = start.rms;
  std::vector<Vec3> psrc;
  for (const Vec3& p : pa) psrc.push_back(fit.rigid.apply(p));
  const std::vector<double> plam(psrc.size(), kPairLambda);
  fit.warp = RbfWarp::fit(psrc, pb, plam, kBetaStart * diag_b_);
  const int rounds = std::max(0, options_.nonrigid_rounds);
  for (int r = 0; r < rounds; ++r) {
    const double f = rounds > 1 ? static_cast<double>(r) / (rounds - 1) : 1.0;
    const double beta = kBetaStart * diag_b_ * std::pow(kBetaEnd / kBetaStart, f);
    std::vector<Vec3> src = psrc, dst = pb;
    match_controls(fit, src, dst, nullptr, nullptr);
    std::vector<double> lam(src.size(), kSampleLambda);
    std::fill(lam.begin(), lam.begin() + static_cast<long>(psrc.size()), kPairLambda);
    fit.warp = RbfWarp::fit(src, dst, lam, beta);
    fit.rounds = r + 1;
  }
  std::vector<Vec3> src, dst;
  match_controls(fit, src, dst, &fit.forward_rms, &fit.backward_rms);
  return fit;
}

void CorrespondenceModel::match_controls(const Fit& fit, std::vector<Vec3>& src, std::vector<Vec3>& dst, double* forward_rms,
                                         double* backward_rms) const {
  const std::vector<Vertex>& ca = controls_a_;
  const std::vector<Vertex>& cb = controls_b_;
  // A's controls onto B, facing the same way.
  std::vector<SurfaceHit> fwd(ca.size());
  parallel::for_each_index(ca.size(), options_.threads, [&](size_t i) {
    Vec3 y, n;
    warp_vertex(fit, ca[i], &y, &n);
    fwd[i] = tree_b_.closest_facing(y, n, kFacing);
  });
  // B's controls onto the warped A (its dense subsample), facing the same way.
  std::vector<Vec3> wd(dense_a_.size()), wn(dense_a_.size());
  parallel::for_each_index(dense_a_.size(), options_.threads, [&](size_t i) { warp_vertex(fit, dense_a_[i], &wd[i], &wn[i]); });
  const PointTree wtree(wd);
  std::vector<std::pair<int, double>> bwd(cb.size(), {-1, 0.0});
  for (size_t j = 0; j < cb.size(); ++j) {
    double d2 = 0.0;
    const int k = wtree.nearest(b_.position(cb[j]), &d2);
    if (k >= 0 && wn[static_cast<size_t>(k)].dot(normals_b_[static_cast<size_t>(cb[j].idx())]) >= kFacing) bwd[j] = {k, std::sqrt(d2)};
  }
  std::vector<double> dist;
  double sq_f = 0.0, sq_b = 0.0;
  const double miss2 = std::pow(kUnmatched * diag_b_, 2);
  for (const SurfaceHit& h : fwd) {
    if (h.found()) dist.push_back(std::sqrt(h.dist2));
    sq_f += h.found() ? std::min(h.dist2, miss2) : miss2;
  }
  for (const auto& [k, d] : bwd) {
    if (k >= 0) dist.push_back(d);
    sq_b += k >= 0 ? std::min(d * d, miss2) : miss2;
  }
  if (forward_rms) *forward_rms = std::sqrt(sq_f / std::max<double>(1.0, static_cast<double>(ca.size()))) / diag_b_;
  if (backward_rms) *backward_rms = std::sqrt(sq_b / std::max<double>(1.0, static_cast<double>(cb.size()))) / diag_b_;
  if (dist.empty()) return;
  // Constraints farther than 3 median distances are outliers (parts that have no counterpart).
  std::nth_element(dist.begin(), dist.begin() + static_cast<long>(dist.size() / 2), dist.end());
  const double cap = std::max(3.0 * dist[dist.size() / 2], 0.01 * diag_b_);
  for (size_t i = 0; i < ca.size(); ++i) {
    if (!fwd[i].found() || std::sqrt(fwd[i].dist2) > cap) continue;
    src.push_back(fit.rigid.apply(a_.position(ca[i])));
    dst.push_back(fwd[i].point);
  }
  for (size_t j = 0; j < cb.size(); ++j) {
    if (bwd[j].first < 0 || bwd[j].second > cap) continue;
    src.push_back(fit.rigid.apply(a_.position(dense_a_[static_cast<size_t>(bwd[j].first)])));
    dst.push_back(b_.position(cb[j]));
  }
}

void CorrespondenceModel::build_back_map() {
  const size_t stride = std::max<size_t>(1, (a_.n_vertices() + kBackSamples - 1) / kBackSamples);
  for (size_t v = 0; v < a_.n_vertices(); v += stride)
    if (!a_.is_isolated(Vertex(static_cast<int>(v)))) back_vertex_.push_back(static_cast<int>(v));
  std::vector<Vec3> pts(back_vertex_.size());
  parallel::for_each_index(pts.size(), options_.threads, [&](size_t i) { pts[i] = warped(Vertex(back_vertex_[i])); });
  back_ = PointTree(std::move(pts));
  // The alignment reported is B onto A: the inverse of the rigid part.
  const Pose p = pose_of(fit_.rigid, fit_.quality());
  alignment_.rotation = p.rotation;
  alignment_.translation = p.translation;
  alignment_.scale = p.scale;
  alignment_.rotation_degrees = p.rotation_degrees;
}

SurfaceHit CorrespondenceModel::land(const Vec3& p, const Vec3& n) const {
  const SurfaceHit any = tree_b_.closest(p);
  const SurfaceHit facing = tree_b_.closest_facing(p, n, 0.0);
  if (!facing.found()) return any;
  return std::sqrt(facing.dist2) <= 2.0 * std::sqrt(any.dist2) + 0.02 * diag_b_ ? facing : any;
}

Partner CorrespondenceModel::partner(Vertex va) const {
  Partner out;
  Vec3 y, n;
  warp_vertex(fit_, va, &y, &n);
  const SurfaceHit hit = land(y, n);
  if (!hit.found()) return out;
  out.vertex = snap(b_, hit.face, hit.point);
  out.surface_point = hit.point;
  out.residual = std::sqrt(hit.dist2) / diag_b_;
  out.normal_agreement = n.dot(normals_b_[static_cast<size_t>(out.vertex.idx())]);
  // Mutual check: the warped A nearest to the landing point should be near where we started.
  double back = 1.0;
  if (back_.size() > 0) {
    const int k = back_.nearest(hit.point);
    back = (a_.position(Vertex(back_vertex_[static_cast<size_t>(k)])) - a_.position(va)).norm() / diag_a_;
  }
  const double facing = std::clamp(out.normal_agreement, 0.0, 1.0);
  const double near = std::exp(-std::pow(out.residual / 0.03, 2));
  const double mutual = std::exp(-std::pow(back / 0.04, 2));
  out.confidence = std::clamp(facing * near * mutual, 0.0, 1.0);
  return out;
}

}  // namespace polymorph::correspond
