// Convex-combination maps of patches onto regular polygons, verified with exact predicates.

#include "polymorph/param/map_patches.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <tuple>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>

#include "boundary.h"

namespace polymorph {

using param_detail::BoundaryEntry;
using param_detail::PatchBoundary;

MappingMethod parse_mapping_method(std::string_view name) {
  if (name == "area") return MappingMethod::kArea;
  if (name == "mean_value") return MappingMethod::kMeanValue;
  if (name == "uniform") return MappingMethod::kUniform;
  if (name == "harmonic") return MappingMethod::kHarmonic;
  throw Error(ErrorCode::kInvalidArgument, "unknown mapping \"" + std::string(name) +
                                               "\" (expected area, mean_value, uniform or harmonic)");
}

std::string_view mapping_method_name(MappingMethod m) {
  switch (m) {
    case MappingMethod::kArea: return "area";
    case MappingMethod::kMeanValue: return "mean_value";
    case MappingMethod::kUniform: return "uniform";
    case MappingMethod::kHarmonic: return "harmonic";
  }
  return "area";
}

namespace {

using SpMat = Eigen::SparseMatrix<double>;
using Mat2 = Eigen::Matrix<double, Eigen::Dynamic, 2>;

double angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }
double angle_between(const Vec2& a, const Vec2& b) {
  return std::atan2(std::abs(a.x() * b.y() - a.y() * b.x()), a.dot(b));
}

/// tan(alpha / 2) for the angle alpha between a and b, stable near 0 and pi.
double half_tan(const Vec3& a, const Vec3& b) {
  const double s = a.cross(b).norm(), c = a.norm() * b.norm() + a.dot(b);
  return c > 1e-300 ? s / c : 1e150;
}

/// cot of the angle between a and b.
double cot(const Vec3& a, const Vec3& b) {
  const double s = a.cross(b).norm();
  return a.dot(b) / std::max(s, 1e-300);
}

using SparseLu = Eigen::SparseLU<SpMat, Eigen::COLAMDOrdering<int>>;

/// The undirected edges of a mapped patch side with at least one interior end, the triangles
/// beside each, and the linear system over the interior vertices that a convex-combination map
/// with these edge weights solves.
///
/// Symmetric weights (uniform, harmonic, and the reweighted area map) give the Laplacian system
/// L_II x_I = -L_IB x_B, solved with a sparse LDL^T whose symbolic analysis is done once and
/// reused by every reweighting iteration (the pattern never changes). Directed weights (Floater's
/// mean-value coordinates) give a non-symmetric row-normalized system, solved with sparse LU.
class InteriorSystem {
 public:
  InteriorSystem(const MappedPatchSide& side, const SurfaceMesh& mesh, int n_boundary)
      : side_(side), mesh_(mesh), nb_(n_boundary), n_(static_cast<int>(side.vertices.size()) - n_boundary) {
    build_edges();
  }

  int unknowns() const { return n_; }
  size_t edges() const { return eu_.size(); }
  /// Triangles beside edge e (-1 for none).
  const std::array<int, 2>& edge_triangles(size_t e) const { return etri_[e]; }

  /// Weights of a method: per undirected edge the weight seen from its first end (wu) and from
  /// its second end (wv). Symmetric methods give wu == wv.
  void weights(MappingMethod method, std::vector<double>& wu, std::vector<double>& wv) const {
    wu.assign(eu_.size(), 0.0);
    wv.assign(eu_.size(), 0.0);
    auto p3 = [&](int l) -> const Vec3& { return mesh_.position(side_.vertices[static_cast<size_t>(l)]); };
    for (size_t e = 0; e < eu_.size(); ++e) {
      const int u = eu_[e], v = ev_[e];
      if (method == MappingMethod::kUniform) {
        wu[e] = wv[e] = 1.0;
        continue;
      }
      const Vec3 d = p3(v) - p3(u);
      const double len = std::max(d.norm(), 1e-300);
      for (int t : etri_[e]) {
        if (t < 0) continue;
        const int k = third_[e][t == etri_[e][0] ? 0 : 1];
        const Vec3 uk = p3(k) - p3(u), vk = p3(k) - p3(v);
        if (method == MappingMethod::kHarmonic) {
          const double c = 0.5 * cot(Vec3(p3(u) - p3(k)), Vec3(p3(v) - p3(k)));
          wu[e] += c;
          wv[e] += c;
        } else {
          wu[e] += half_tan(d, uk) / len;
          wv[e] += half_tan(Vec3(-d), vk) / len;
        }
      }
    }
    if (method == MappingMethod::kMeanValue || method == MappingMethod::kArea) {
      // Keep every weight positive and finite: at least a tiny fraction of the largest weight
      // at the same vertex.
      std::vector<double> mx(side_.vertices.size(), 0.0);
      for (size_t e = 0; e < eu_.size(); ++e) {
        if (std::isfinite(wu[e])) mx[static_cast<size_t>(eu_[e])] = std::max(mx[static_cast<size_t>(eu_[e])], wu[e]);
        if (std::isfinite(wv[e])) mx[static_cast<size_t>(ev_[e])] = std::max(mx[static_cast<size_t>(ev_[e])], wv[e]);
      }
      for (double& m : mx)
        if (!(m > 0)) m = 1.0;
      for (size_t e = 0; e < eu_.size(); ++e) {
        const double mu = mx[static_cast<size_t>(eu_[e])], mv = mx[static_cast<size_t>(ev_[e])];
        wu[e] = std::isfinite(wu[e]) ? std::clamp(wu[e], 1e-12 * mu, mu) : mu;
        wv[e] = std::isfinite(wv[e]) ? std::clamp(wv[e], 1e-12 * mv, mv) : mv;
      }
    }
  }

  /// Solves the symmetric system with edge weights w (all positive for a bijection) and writes
  /// the interior positions into uv. The first call analyzes the pattern; later calls only
  /// factorize numerically.
  /// \return false (uv unchanged) when the factorization fails or a position is not finite.
  bool try_solve_symmetric(const std::vector<double>& w, std::vector<Vec2>& uv) {
    if (!sym_built_) build_matrix(true);
    double* val = A_.valuePtr();
    std::fill(val, val + A_.nonZeros(), 0.0);
    Mat2 rhs = Mat2::Zero(n_, 2);
    for (size_t e = 0; e < eu_.size(); ++e) {
      const int u = eu_[e], v = ev_[e];
      const double we = w[e];
      if (u >= nb_) val[diag_[static_cast<size_t>(u - nb_)]] += we;
      if (v >= nb_) val[diag_[static_cast<size_t>(v - nb_)]] += we;
      if (u >= nb_ && v >= nb_) {
        val[slot_uv_[e]] -= we;
        val[slot_vu_[e]] -= we;
      } else if (u >= nb_) {
        rhs.row(u - nb_) += we * uv[static_cast<size_t>(v)].transpose();
      } else {
        rhs.row(v - nb_) += we * uv[static_cast<size_t>(u)].transpose();
      }
    }
    if (!ldlt_analyzed_) {
      ldlt_.analyzePattern(A_);
      ldlt_analyzed_ = true;
    }
    ldlt_.factorize(A_);
    if (ldlt_.info() != Eigen::Success) return false;
    Mat2 x = ldlt_.solve(rhs);
    x += ldlt_.solve(Mat2(rhs - A_ * x));  // one step of iterative refinement
    if (!x.allFinite()) return false;
    for (int i = 0; i < n_; ++i) uv[static_cast<size_t>(nb_ + i)] = Vec2(x(i, 0), x(i, 1));
    return true;
  }

  void solve_symmetric(const std::vector<double>& w, std::vector<Vec2>& uv, const std::string& where) {
    if (!try_solve_symmetric(w, uv))
      throw Error(ErrorCode::kMappingFailed, where + ": the linear system could not be solved");
  }

  /// Solves the row-normalized system of directed weights (wu seen from eu, wv from ev).
  void solve_general(const std::vector<double>& wu, const std::vector<double>& wv, std::vector<Vec2>& uv,
                     const std::string& where) {
    if (!gen_built_) build_matrix(false);
    std::vector<double> rowsum(static_cast<size_t>(n_), 0.0);
    for (size_t e = 0; e < eu_.size(); ++e) {
      if (eu_[e] >= nb_) rowsum[static_cast<size_t>(eu_[e] - nb_)] += wu[e];
      if (ev_[e] >= nb_) rowsum[static_cast<size_t>(ev_[e] - nb_)] += wv[e];
    }
    double* val = A_.valuePtr();
    std::fill(val, val + A_.nonZeros(), 0.0);
    for (int r = 0; r < n_; ++r) val[diag_[static_cast<size_t>(r)]] = 1.0;
    Mat2 rhs = Mat2::Zero(n_, 2);
    for (size_t e = 0; e < eu_.size(); ++e) {
      const int u = eu_[e], v = ev_[e];
      if (u >= nb_) {
        const double a = wu[e] / rowsum[static_cast<size_t>(u - nb_)];
        if (v >= nb_)
          val[slot_uv_[e]] -= a;
        else
          rhs.row(u - nb_) += a * uv[static_cast<size_t>(v)].transpose();
      }
      if (v >= nb_) {
        const double a = wv[e] / rowsum[static_cast<size_t>(v - nb_)];
        if (u >= nb_)
          val[slot_vu_[e]] -= a;
        else
          rhs.row(v - nb_) += a * uv[static_cast<size_t>(u)].transpose();
      }
    }
    SparseLu lu;
    lu.analyzePattern(A_);
    lu.factorize(A_);
    if (lu.info() != Eigen::Success)
      throw Error(ErrorCode::kMappingFailed, where + ": the linear system could not be factorized");
    Mat2 x = lu.solve(rhs);
    x += lu.solve(Mat2(rhs - A_ * x));
    store(x, uv, where);
  }

 private:
  void store(const Mat2& x, std::vector<Vec2>& uv, const std::string& where) const {
    for (int i = 0; i < n_; ++i) {
      if (!std::isfinite(x(i, 0)) || !std::isfinite(x(i, 1)))
        throw Error(ErrorCode::kMappingFailed, where + ": the solve gave a non-finite position");
      uv[static_cast<size_t>(nb_ + i)] = Vec2(x(i, 0), x(i, 1));
    }
  }

  void build_edges() {
    // (min, max, triangle, third vertex) per triangle edge, grouped by the vertex pair.
    struct Half {
      int a, b, t, k;
    };
    std::vector<Half> hs;
    hs.reserve(side_.triangles.size() * 3);
    for (size_t t = 0; t < side_.triangles.size(); ++t) {
      const auto& tr = side_.triangles[t];
      for (int c = 0; c < 3; ++c) {
        const int i = tr[static_cast<size_t>(c)], j = tr[static_cast<size_t>((c + 1) % 3)], k = tr[static_cast<size_t>((c + 2) % 3)];
        if (i < nb_ && j < nb_) continue;
        hs.push_back({std::min(i, j), std::max(i, j), static_cast<int>(t), k});
      }
    }
    std::sort(hs.begin(), hs.end(), [](const Half& x, const Half& y) { return std::tie(x.a, x.b, x.t) < std::tie(y.a, y.b, y.t); });
    for (size_t i = 0; i < hs.size();) {
      size_t j = i;
      std::array<int, 2> tris{-1, -1}, third{-1, -1};
      int n = 0;
      while (j < hs.size() && hs[j].a == hs[i].a && hs[j].b == hs[i].b) {
        if (n < 2) {
          tris[static_cast<size_t>(n)] = hs[j].t;
          third[static_cast<size_t>(n)] = hs[j].k;
        }
        ++n;
        ++j;
      }
      eu_.push_back(hs[i].a);
      ev_.push_back(hs[i].b);
      etri_.push_back(tris);
      third_.push_back(third);
      i = j;
    }
  }

  void build_matrix(bool symmetric) {
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(static_cast<size_t>(n_) + 2 * eu_.size());
    for (int i = 0; i < n_; ++i) trip.emplace_back(i, i, 1.0);
    for (size_t e = 0; e < eu_.size(); ++e)
      if (eu_[e] >= nb_ && ev_[e] >= nb_) {
        trip.emplace_back(eu_[e] - nb_, ev_[e] - nb_, 1.0);
        trip.emplace_back(ev_[e] - nb_, eu_[e] - nb_, 1.0);
      }
    A_.resize(n_, n_);
    A_.setFromTriplets(trip.begin(), trip.end());
    A_.makeCompressed();
    auto find = [&](int r, int c) {
      const int* inner = A_.innerIndexPtr();
      const int b = A_.outerIndexPtr()[c], e = A_.outerIndexPtr()[c + 1];
      return static_cast<int>(std::lower_bound(inner + b, inner + e, r) - inner);
    };
    diag_.resize(static_cast<size_t>(n_));
    for (int i = 0; i < n_; ++i) diag_[static_cast<size_t>(i)] = find(i, i);
    slot_uv_.assign(eu_.size(), -1);
    slot_vu_.assign(eu_.size(), -1);
    for (size_t e = 0; e < eu_.size(); ++e)
      if (eu_[e] >= nb_ && ev_[e] >= nb_) {
        slot_uv_[e] = find(eu_[e] - nb_, ev_[e] - nb_);
        slot_vu_[e] = find(ev_[e] - nb_, eu_[e] - nb_);
      }
    sym_built_ = symmetric;
    gen_built_ = !symmetric;
    ldlt_analyzed_ = false;
  }

  const MappedPatchSide& side_;
  const SurfaceMesh& mesh_;
  int nb_, n_;
  std::vector<int> eu_, ev_;
  std::vector<std::array<int, 2>> etri_, third_;
  SpMat A_;
  std::vector<int> diag_, slot_uv_, slot_vu_;
  Eigen::SimplicialLDLT<SpMat> ldlt_;
  bool sym_built_ = false, gen_built_ = false, ldlt_analyzed_ = false;
};

/// Orientation with a static floating-point filter (Shewchuk's error bound for orient2d);
/// only uncertain signs go to the exact predicate.
int orientation_filtered(const Vec2& p, const Vec2& q, const Vec2& r) {
  const double l = (q.x() - p.x()) * (r.y() - p.y()), rr = (q.y() - p.y()) * (r.x() - p.x());
  const double det = l - rr, bound = 3.3306690738754716e-16 * (std::abs(l) + std::abs(rr));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  return orientation_2d(p, q, r);
}

int count_flips(const std::vector<Vec2>& uv, const std::vector<std::array<int, 3>>& triangles) {
  int flips = 0;
  for (const auto& t : triangles)
    if (orientation_filtered(uv[static_cast<size_t>(t[0])], uv[static_cast<size_t>(t[1])], uv[static_cast<size_t>(t[2])]) <= 0)
      ++flips;
  return flips;
}

double tri_area_2d(const Vec2& a, const Vec2& b, const Vec2& c) {
  return 0.5 * ((b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x()));
}

/// Per-triangle log(2D share / 3D share); NaN for triangles of zero 3D area.
std::vector<double> log_area_ratios(const SurfaceMesh& mesh, const MappedPatchSide& s) {
  const size_t nt = s.triangles.size();
  std::vector<double> a2(nt), a3(nt), out(nt);
  double s2 = 0, s3 = 0;
  for (size_t f = 0; f < nt; ++f) {
    const auto& t = s.triangles[f];
    a2[f] = tri_area_2d(s.uv[static_cast<size_t>(t[0])], s.uv[static_cast<size_t>(t[1])], s.uv[static_cast<size_t>(t[2])]);
    a3[f] = mesh.face_area(s.faces[f]);
    s2 += a2[f];
    s3 += a3[f];
  }
  for (size_t f = 0; f < nt; ++f) {
    const double share3 = s3 > 0 ? a3[f] / s3 : 0.0;
    out[f] = share3 > 1e-300 && a2[f] > 0 ? std::log((a2[f] / s2) / share3) : std::nan("");
  }
  return out;
}

double rms(const std::vector<double>& v) {
  double sum = 0;
  size_t n = 0;
  for (double x : v)
    if (!std::isnan(x)) {
      sum += x * x;
      ++n;
    }
  return n ? std::sqrt(sum / static_cast<double>(n)) : 0.0;
}

std::string where(int p, char mesh_name) {
  return "patch " + std::to_string(p) + " (mesh " + std::string(1, mesh_name) + ")";
}

/// The local mesh of one mesh's half of a patch: the boundary loop first (local ids 0 .. nb - 1,
/// placed on the polygon sides by chain parameter), then the interior vertices in order of
/// first use by `faces` (at the origin until solved). \throw kMappingFailed unless a disk.
MappedPatchSide local_side(const SurfaceMesh& mesh, const std::vector<Face>& faces, const std::vector<BoundaryEntry>& loop,
                           const std::vector<Vec2>& corners, const std::vector<PolygonSide>& sides, const std::string& at) {
  MappedPatchSide s;
  std::vector<int> local(mesh.n_vertices(), -1);
  const int n = static_cast<int>(corners.size());
  for (const BoundaryEntry& e : loop) {
    local[static_cast<size_t>(e.v.idx())] = static_cast<int>(s.vertices.size());
    s.boundary.push_back(static_cast<int>(s.vertices.size()));
    s.boundary_side.push_back(e.side);
    s.boundary_chain_t.push_back(e.t);
    s.vertices.push_back(e.v);
    Vec2 uv;
    if (e.corner) {
      uv = corners[static_cast<size_t>(e.side)];
    } else {
      const PolygonSide& ps = sides[static_cast<size_t>(e.side)];
      const double f = ps.reversed ? (ps.t1 - e.t) / (ps.t1 - ps.t0) : (e.t - ps.t0) / (ps.t1 - ps.t0);
      const Vec2& c0 = corners[static_cast<size_t>(e.side)];
      const Vec2& c1 = corners[static_cast<size_t>((e.side + 1) % n)];
      uv = c0 + f * (c1 - c0);
    }
    s.uv.push_back(uv);
  }
  const int nb = static_cast<int>(s.vertices.size());
  for (Face f : faces) {
    std::array<int, 3> t{};
    const auto vs = mesh.vertices(f);
    for (int k = 0; k < 3; ++k) {
      int& l = local[static_cast<size_t>(vs[static_cast<size_t>(k)].idx())];
      if (l < 0) {
        l = static_cast<int>(s.vertices.size());
        s.vertices.push_back(vs[static_cast<size_t>(k)]);
        s.uv.push_back(Vec2::Zero());
      }
      t[static_cast<size_t>(k)] = l;
    }
    s.triangles.push_back(t);
    s.faces.push_back(f);
  }
  // A disk: V - E + F = 1 (E counted from the triangles: interior edges twice, boundary once).
  const long nv = static_cast<long>(s.vertices.size()), nf = static_cast<long>(s.triangles.size());
  const long ne = (3 * nf + nb) / 2;
  if (nv - ne + nf != 1)
    throw Error(ErrorCode::kMappingFailed, at + " is not a topological disk (Euler characteristic " +
                                               std::to_string(nv - ne + nf) + ")");
  return s;
}

/// The first solve of the interior with the method's weights; for the area map, `w` returns
/// the symmetric weights the reweighting starts from. \throw kMappingFailed when it flips.
void solve_initial(InteriorSystem& sys, MappedPatchSide& s, MappingMethod method, std::vector<double>& w, int patch,
                   PatchMapStats& stats, const std::string& at) {
  std::vector<double> wu, wv;
  bool solved = true;
  if (method == MappingMethod::kMeanValue) {
    sys.weights(method, wu, wv);
    sys.solve_general(wu, wv, s.uv, at);
  } else if (method == MappingMethod::kUniform || method == MappingMethod::kHarmonic) {
    sys.weights(method, w, wv);
    sys.solve_symmetric(w, s.uv, at);
  } else {
    // The area map starts from symmetrized mean-value weights: positive (a bijection) and,
    // unlike Tutte's, aware of the triangles' shapes and sizes.
    sys.weights(MappingMethod::kMeanValue, wu, wv);
    w.resize(wu.size());
    for (size_t e = 0; e < w.size(); ++e) w[e] = 0.5 * (wu[e] + wv[e]);
    solved = sys.try_solve_symmetric(w, s.uv);
    if (!solved || count_flips(s.uv, s.triangles) > 0) {
      // Weights of a nearly degenerate patch can be too skewed for double precision; the
      // reweighting then starts from Tutte's weights instead.
      sys.weights(MappingMethod::kUniform, w, wv);
      solved = sys.try_solve_symmetric(w, s.uv);
      stats.started_from_uniform = true;
    }
  }
  int flips = solved ? count_flips(s.uv, s.triangles) : static_cast<int>(s.triangles.size());
  if (flips > 0) {
    if (method == MappingMethod::kHarmonic)
      throw Error(ErrorCode::kMappingFailed,
                  at + ": the harmonic map inverts " + std::to_string(flips) +
                      " triangles (negative cotangent weights); use mapping area or mean_value",
                  {{"patch", patch}, {"flips", flips}});
    throw Error(ErrorCode::kMappingFailed,
                at + ": the " + std::string(mapping_method_name(method)) + " map has " +
                    std::to_string(flips) + " inverted or zero-area triangles (numerical failure)",
                {{"patch", patch}, {"flips", flips}});
  }
}

/// Area map: iterative reweighting from the weights w of the first solve.
/// An edge whose triangles are too large in the plane (relative to their 3D share) becomes a
/// stiffer spring, so its region contracts and the others grow. Weights stay symmetric and
/// positive, so every iterate is a Tutte embedding (a bijection in exact arithmetic); iterates
/// that flip numerically, or do not improve, are rejected and the step shrinks. The best
/// iterate is kept. Only the numerical factorization is redone per iteration.
void reweight_area(InteriorSystem& sys, const SurfaceMesh& mesh, MappedPatchSide& s, std::vector<double>& w,
                   const MappingOptions& opt, PatchMapStats& stats) {
  const size_t nt = s.triangles.size();
  std::vector<double> a3(nt);
  double s3 = 0;
  for (size_t f = 0; f < nt; ++f) s3 += a3[f] = mesh.face_area(s.faces[f]);
  auto log_ratios = [&](const std::vector<Vec2>& uv, std::vector<double>& lr) {
    double s2 = 0, sum = 0;
    size_t cnt = 0;
    lr.resize(nt);
    for (size_t f = 0; f < nt; ++f) {
      const auto& t = s.triangles[f];
      lr[f] = tri_area_2d(uv[static_cast<size_t>(t[0])], uv[static_cast<size_t>(t[1])], uv[static_cast<size_t>(t[2])]);
      s2 += lr[f];
    }
    for (size_t f = 0; f < nt; ++f) {
      const double share3 = a3[f] / s3;
      if (share3 > 1e-300 && lr[f] > 0) {
        lr[f] = std::log((lr[f] / s2) / share3);
        sum += lr[f] * lr[f];
        ++cnt;
      } else {
        lr[f] = std::nan("");
      }
    }
    return cnt ? std::sqrt(sum / static_cast<double>(cnt)) : 0.0;
  };
  std::vector<double> lr_best, lr_trial, w_trial(w.size());
  std::vector<Vec2> trial_uv = s.uv;
  double best = log_ratios(s.uv, lr_best);
  double step = opt.area_exponent;
  int accepted = 0;
  for (int it = 0; it < opt.area_iterations && step > 1.0 / 64; ++it) {
    for (size_t e = 0; e < w.size(); ++e) {
      double l = 0;
      int c = 0;
      for (int t : sys.edge_triangles(e))
        if (t >= 0 && !std::isnan(lr_best[static_cast<size_t>(t)])) {
          l += lr_best[static_cast<size_t>(t)];
          ++c;
        }
      w_trial[e] = w[e] * std::exp(step * std::clamp(c ? l / c : 0.0, -3.0, 3.0));
    }
    trial_uv = s.uv;
    const bool ok = sys.try_solve_symmetric(w_trial, trial_uv) && count_flips(trial_uv, s.triangles) == 0;
    const double dist = ok ? log_ratios(trial_uv, lr_trial) : 0.0;
    if (ok && dist < best) {
      const bool small_gain = dist > best * (1.0 - opt.area_tolerance);
      best = dist;
      std::swap(s.uv, trial_uv);
      std::swap(w, w_trial);
      std::swap(lr_best, lr_trial);
      ++accepted;
      if (small_gain) break;
    } else {
      step *= 0.5;
    }
  }
  stats.iterations = accepted;
}

/// Maps one mesh's half of a patch.
MappedPatchSide map_side(const SurfaceMesh& mesh, const std::vector<Face>& faces,
                         const std::vector<BoundaryEntry>& loop, const std::vector<Vec2>& corners,
                         const std::vector<PolygonSide>& sides, const MappingOptions& opt, int patch,
                         char mesh_name, PatchMapStats& stats) {
  const std::string at = where(patch, mesh_name);
  MappedPatchSide s = local_side(mesh, faces, loop, corners, sides, at);
  const int nb = static_cast<int>(loop.size());
  InteriorSystem sys(s, mesh, nb);
  if (sys.unknowns() > 0) {
    std::vector<double> w;
    solve_initial(sys, s, opt.method, w, patch, stats, at);
    if (opt.method == MappingMethod::kArea) reweight_area(sys, mesh, s, w, opt, stats);
  }
  refresh_mapping_stats(mesh, s, stats);
  if (stats.flips > 0)
    throw Error(ErrorCode::kMappingFailed,
                at + ": " + std::to_string(stats.flips) + " inverted or zero-area triangles in the plane",
                {{"patch", patch}, {"flips", stats.flips}});
  return s;
}

}  // namespace

void refresh_mapping_stats(const SurfaceMesh& mesh, const MappedPatchSide& side, PatchMapStats& stats) {
  const int iterations = stats.iterations;
  const bool from_uniform = stats.started_from_uniform;
  stats = mapping_stats(mesh, side);
  stats.iterations = iterations;
  stats.started_from_uniform = from_uniform;
}

PatchMapStats mapping_stats(const SurfaceMesh& mesh, const MappedPatchSide& side) {
  PatchMapStats st;
  st.flips = count_flips(side.uv, side.triangles);
  st.area_distortion = rms(log_area_ratios(mesh, side));
  double sum = 0;
  size_t n = 0;
  for (size_t f = 0; f < side.triangles.size(); ++f) {
    const auto& t = side.triangles[f];
    for (int c = 0; c < 3; ++c) {
      const size_t i = static_cast<size_t>(t[static_cast<size_t>(c)]), j = static_cast<size_t>(t[static_cast<size_t>((c + 1) % 3)]),
                   k = static_cast<size_t>(t[static_cast<size_t>((c + 2) % 3)]);
      const Vec3& p = mesh.position(side.vertices[i]);
      const double a3 = angle_between(Vec3(mesh.position(side.vertices[j]) - p), Vec3(mesh.position(side.vertices[k]) - p));
      const double a2 = angle_between(Vec2(side.uv[j] - side.uv[i]), Vec2(side.uv[k] - side.uv[i]));
      sum += std::abs(a2 - a3);
      ++n;
    }
  }
  st.angle_distortion = n ? sum / static_cast<double>(n) : 0.0;
  return st;
}

nlohmann::json mapping_stats_json(const std::vector<PatchMap>& maps, MappingMethod method) {
  nlohmann::json out;
  out["method"] = std::string(mapping_method_name(method));
  int flips = 0;
  double area = 0, angle = 0;
  nlohmann::json patches = nlohmann::json::array();
  auto side = [&](const MappedPatchSide& s, const PatchMapStats& st) {
    flips += st.flips;
    area += st.area_distortion;
    angle += st.angle_distortion;
    return nlohmann::json{{"flips", st.flips},
                          {"area_distortion", st.area_distortion},
                          {"angle_distortion", st.angle_distortion},
                          {"iterations", st.iterations},
                          {"started_from_uniform", st.started_from_uniform},
                          {"vertices", s.vertices.size()},
                          {"triangles", s.triangles.size()}};
  };
  for (const PatchMap& pm : maps)
    patches.push_back({{"patch", pm.patch}, {"sides", pm.sides.size()}, {"a", side(pm.a, pm.stats_a)}, {"b", side(pm.b, pm.stats_b)}});
  const double n = maps.empty() ? 1.0 : 2.0 * static_cast<double>(maps.size());
  out["flips"] = flips;
  out["area_distortion"] = area / n;
  out["area_distortion_sum"] = area;
  out["angle_distortion"] = angle / n;
  out["patches"] = std::move(patches);
  return out;
}

PatchMap map_patch(const Decomposition& d, const MappingPlan& plan, int patch, const MappingOptions& opt) {
  if (patch < 0 || patch >= static_cast<int>(d.patches.size()))
    throw Error(ErrorCode::kInvalidArgument, "map_patch: no patch " + std::to_string(patch));
  const PatchBoundary pb = param_detail::patch_boundary(d, plan, patch);
  PatchMap pm;
  pm.patch = patch;
  pm.sides = pb.sides;
  const int n = static_cast<int>(pb.sides.size());
  for (int k = 0; k < n; ++k) {
    const double a = 2.0 * std::numbers::pi * k / n;
    pm.corners.emplace_back(std::cos(a), std::sin(a));
  }
  const Patch& p = d.patches[static_cast<size_t>(patch)];
  pm.a = map_side(d.mesh_a, p.faces_a, pb.a, pm.corners, pm.sides, opt, patch, 'a', pm.stats_a);
  pm.b = map_side(d.mesh_b, p.faces_b, pb.b, pm.corners, pm.sides, opt, patch, 'b', pm.stats_b);
  return pm;
}

std::vector<PatchMap> map_patches(Decomposition& d, const MappingOptions& opt) {
  const MappingPlan plan = prepare_for_mapping(d);
  std::vector<PatchMap> out;
  out.reserve(d.patches.size());
  for (int p = 0; p < static_cast<int>(d.patches.size()); ++p) out.push_back(map_patch(d, plan, p, opt));
  return out;
}

}  // namespace polymorph
