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

// Tunables, measured on human_man -> human_woman, spot -> blub and torus -> bob (tests/engine/suggest_test.cpp).
constexpr double kBetaStart = 0.25;   // warp kernel width, first round (fraction of B's diagonal)
constexpr double kBetaEnd = 0.06;     // last round
constexpr double kPairLambda = 1e-6;  // picked pairs: interpolated
constexpr double kSampleLambda = 0.5; // closest-point constraints: soft
constexpr double kFacing = 0.3;       // minimum normal agreement of a closest-point constraint
constexpr int kBackSamples = 20000;   // warped A vertices kept for the mutual check
constexpr double kAmbiguousAxes = 0.8;  // variance ratio above which two principal axes may swap

// Farthest-point sampling of `count` vertices by Euclidean distance (deterministic: starts at the
// vertex farthest from the mean).
std::vector<Vertex> euclidean_fps(const SurfaceMesh& m, int count) {
  const auto& pos = m.positions();
  const size_t n = pos.size();
  std::vector<Vertex> out;
  if (n == 0 || count <= 0) return out;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : pos) mean += p;
  mean /= static_cast<double>(n);
  std::vector<double> d(n);
  for (size_t i = 0; i < n; ++i) d[i] = m.is_isolated(Vertex(static_cast<int>(i))) ? -1.0 : (pos[i] - mean).squaredNorm();
  for (int k = 0; k < count && k < static_cast<int>(n); ++k) {
    const size_t best = static_cast<size_t>(std::max_element(d.begin(), d.end()) - d.begin());
    if (!(d[best] > 0.0) && k > 0) break;
    out.push_back(Vertex(static_cast<int>(best)));
    for (size_t i = 0; i < n; ++i)
      if (d[i] >= 0.0) d[i] = k == 0 ? (pos[i] - pos[best]).squaredNorm() : std::min(d[i], (pos[i] - pos[best]).squaredNorm());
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
// and every axis order as well when two axes of either mesh have nearly equal variances.
std::vector<Eigen::Matrix3d> start_rotations(const PrincipalFrame& fa, const PrincipalFrame& fb) {
  auto ambiguous = [](const Vec3& v) {
    return v[1] > kAmbiguousAxes * v[0] || v[2] > kAmbiguousAxes * v[1];
  };
  const bool all_orders = ambiguous(fa.variances) || ambiguous(fb.variances);
  std::array<int, 3> perm{0, 1, 2};
  std::vector<Eigen::Matrix3d> out;
  do {
    for (int s = 0; s < 8; ++s) {
      Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
      for (int k = 0; k < 3; ++k) p(perm[static_cast<size_t>(k)], k) = (s >> k & 1) ? -1.0 : 1.0;
      const Eigen::Matrix3d r = fb.axes * p * fa.axes.transpose();
      if (r.determinant() > 0.0) out.push_back(r);
    }
  } while (all_orders && std::next_permutation(perm.begin(), perm.end()));
  return out;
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
        tree_a_ = TriangleTree(a);
      },
      [&] {
        normals_b_ = vertex_normals(b);
        tree_b_ = TriangleTree(b);
      });
  align_rigid(fa, fb);
  refine_nonrigid(fa, fb);
  build_back_map();
}

void CorrespondenceModel::align_rigid(const std::vector<Vertex>& fa, const std::vector<Vertex>& fb) {
  std::vector<Vec3> pa, pb;
  for (size_t i = 0; i < fa.size(); ++i) {
    pa.push_back(a_.position(fa[i]));
    pb.push_back(b_.position(fb[i]));
  }
  alignment_.pairs = static_cast<int>(pa.size());
  if (const auto t = fit_similarity(pa, pb, {}, true)) {
    rigid_ = *t;
    alignment_.method = AlignmentMethod::kPairs;
    alignment_.rms = pair_rms(rigid_, pa, pb) / diag_b_;
    return;
  }
  // Fewer than 3 pairs (or collinear ones): principal-axes starts, coarse ICP from each, the
  // best few refined; the picked pairs (if any) pull in every round and count in the score.
  alignment_.method = AlignmentMethod::kPrincipalAxes;
  const PrincipalFrame fra = principal_frame(a_), frb = principal_frame(b_);
  const std::vector<Eigen::Matrix3d> starts = start_rotations(fra, frb);
  const double s0 = fra.area > 0.0 ? std::sqrt(frb.area / fra.area) : 1.0;
  const SurfaceSamples coarse_a = sample_surface(a_, std::min(400, options_.icp_samples), 11);
  const SurfaceSamples coarse_b = sample_surface(b_, std::min(400, options_.icp_samples), 12);
  IcpProblem pr;
  pr.a = &coarse_a;
  pr.b = &coarse_b;
  pr.tree_a = &tree_a_;
  pr.tree_b = &tree_b_;
  pr.pair_a = pa;
  pr.pair_b = pb;
  pr.pair_weight = pa.empty() ? 0.0 : 0.2;
  pr.diag_b = diag_b_;
  pr.iterations = std::max(5, options_.icp_iterations / 3);
  pr.threads = options_.threads;
  auto scored = [&](const IcpFit& f) { return f.score + pair_rms(f.transform, pa, pb) / diag_b_; };
  std::vector<std::pair<double, IcpFit>> fits;
  for (const Eigen::Matrix3d& r : starts) {
    Similarity s;
    s.rotation = r;
    s.scale = s0;
    s.translation = frb.centroid - s0 * (r * fra.centroid);
    const IcpFit f = symmetric_icp(pr, s);
    fits.emplace_back(scored(f), f);
  }
  std::sort(fits.begin(), fits.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
  const SurfaceSamples fine_a = sample_surface(a_, options_.icp_samples, 21);
  const SurfaceSamples fine_b = sample_surface(b_, options_.icp_samples, 22);
  pr.a = &fine_a;
  pr.b = &fine_b;
  pr.iterations = options_.icp_iterations;
  double best = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < std::min<size_t>(3, fits.size()); ++k) {
    const IcpFit f = symmetric_icp(pr, fits[k].second.transform);
    const double sc = scored(f);
    if (sc < best) {
      best = sc;
      rigid_ = f.transform;
      alignment_.rms = f.rms;
    }
  }
  alignment_.candidates = static_cast<int>(starts.size());
}

void CorrespondenceModel::refine_nonrigid(const std::vector<Vertex>& fa, const std::vector<Vertex>& fb) {
  std::vector<Vec3> psrc, pdst;
  for (size_t i = 0; i < fa.size(); ++i) {
    psrc.push_back(rigid_.apply(a_.position(fa[i])));
    pdst.push_back(b_.position(fb[i]));
  }
  const std::vector<double> plam(psrc.size(), kPairLambda);
  warp_ = RbfWarp::fit(psrc, pdst, plam, kBetaStart * diag_b_);
  const int rounds = std::max(0, options_.nonrigid_rounds);
  if (rounds == 0) return;
  const std::vector<Vertex> ca = euclidean_fps(a_, options_.nonrigid_controls);
  const std::vector<Vertex> cb = euclidean_fps(b_, options_.nonrigid_controls);
  const size_t stride = std::max<size_t>(1, (a_.n_vertices() + kBackSamples - 1) / kBackSamples);
  std::vector<Vertex> dense;
  for (size_t v = 0; v < a_.n_vertices(); v += stride)
    if (!a_.is_isolated(Vertex(static_cast<int>(v)))) dense.push_back(Vertex(static_cast<int>(v)));
  for (Vertex v : ca) dense.push_back(v);
  double last_rms = 0.0;
  for (int r = 0; r < rounds; ++r) {
    const double f = rounds > 1 ? static_cast<double>(r) / (rounds - 1) : 1.0;
    const double beta = kBetaStart * diag_b_ * std::pow(kBetaEnd / kBetaStart, f);
    std::vector<Vec3> src = psrc, dst = pdst;
    std::vector<double> dist;
    // A's controls onto B.
    std::vector<SurfaceHit> fwd(ca.size());
    parallel::for_each_index(ca.size(), options_.threads, [&](size_t i) {
      fwd[i] = tree_b_.closest_facing(warped(ca[i]), warped_normal(ca[i]), kFacing);
    });
    // B's controls onto the warped A.
    std::vector<Vec3> wd(dense.size()), wn(dense.size());
    parallel::for_each_index(dense.size(), options_.threads, [&](size_t i) {
      wd[i] = warped(dense[i]);
      wn[i] = warped_normal(dense[i]);
    });
    const PointTree wtree(wd);
    std::vector<std::pair<int, double>> bwd(cb.size(), {-1, 0.0});
    for (size_t j = 0; j < cb.size(); ++j) {
      double d2 = 0.0;
      const int k = wtree.nearest(b_.position(cb[j]), &d2);
      if (k >= 0 && wn[static_cast<size_t>(k)].dot(normals_b_[static_cast<size_t>(cb[j].idx())]) >= kFacing) bwd[j] = {k, std::sqrt(d2)};
    }
    for (const SurfaceHit& h : fwd)
      if (h.found()) dist.push_back(std::sqrt(h.dist2));
    for (const auto& [k, d] : bwd)
      if (k >= 0) dist.push_back(d);
    if (dist.empty()) break;
    double sq = 0.0;
    for (const SurfaceHit& h : fwd)
      if (h.found()) sq += h.dist2;
    last_rms = std::sqrt(sq / std::max<double>(1.0, static_cast<double>(ca.size()))) / diag_b_;
    std::vector<double> sorted = dist;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2), sorted.end());
    const double cap = std::max(3.0 * sorted[sorted.size() / 2], 0.01 * diag_b_);
    std::vector<double> lam = plam;
    for (size_t i = 0; i < ca.size(); ++i) {
      if (!fwd[i].found() || std::sqrt(fwd[i].dist2) > cap) continue;
      src.push_back(rigid_.apply(a_.position(ca[i])));
      dst.push_back(fwd[i].point);
      lam.push_back(kSampleLambda);
    }
    for (size_t j = 0; j < cb.size(); ++j) {
      if (bwd[j].first < 0 || bwd[j].second > cap) continue;
      src.push_back(rigid_.apply(a_.position(dense[static_cast<size_t>(bwd[j].first)])));
      dst.push_back(b_.position(cb[j]));
      lam.push_back(kSampleLambda);
    }
    warp_ = RbfWarp::fit(src, dst, lam, beta);
    alignment_.nonrigid_rounds = r + 1;
  }
  alignment_.nonrigid_rms = last_rms;
}

void CorrespondenceModel::build_back_map() {
  const size_t stride = std::max<size_t>(1, (a_.n_vertices() + kBackSamples - 1) / kBackSamples);
  for (size_t v = 0; v < a_.n_vertices(); v += stride)
    if (!a_.is_isolated(Vertex(static_cast<int>(v)))) back_vertex_.push_back(static_cast<int>(v));
  std::vector<Vec3> pts(back_vertex_.size());
  parallel::for_each_index(pts.size(), options_.threads, [&](size_t i) { pts[i] = warped(Vertex(back_vertex_[i])); });
  back_ = PointTree(std::move(pts));
  // The alignment reported is B onto A: the inverse of rigid_.
  const Similarity inv = rigid_.inverse();
  alignment_.rotation = inv.rotation;
  alignment_.translation = inv.translation;
  alignment_.scale = inv.scale;
  alignment_.rotation_degrees = Eigen::AngleAxisd(inv.rotation).angle() * 180.0 / M_PI;
}

SurfaceHit CorrespondenceModel::land(const Vec3& p, const Vec3& n) const {
  const SurfaceHit any = tree_b_.closest(p);
  const SurfaceHit facing = tree_b_.closest_facing(p, n, 0.0);
  if (!facing.found()) return any;
  return std::sqrt(facing.dist2) <= 2.0 * std::sqrt(any.dist2) + 0.02 * diag_b_ ? facing : any;
}

Partner CorrespondenceModel::partner(Vertex va) const {
  Partner out;
  const Vec3 y = warped(va), n = warped_normal(va);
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
