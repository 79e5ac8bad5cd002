// Convex-combination maps of patches onto regular polygons, verified with exact predicates.

#include "polymorph/param/map_patches.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <tuple>

#include <Eigen/IterativeLinearSolvers>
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

/// Preconditions an iterative solve with the LU factors of a nearby matrix (the previous
/// reweighting iterate), so most iterations of the area mapping need no new factorization.
class FactorPreconditioner {
 public:
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic };
  FactorPreconditioner() = default;
  template <class M> explicit FactorPreconditioner(const M&) {}
  void set(const SparseLu* lu) { lu_ = lu; }
  template <class M> FactorPreconditioner& analyzePattern(const M&) { return *this; }
  template <class M> FactorPreconditioner& factorize(const M&) { return *this; }
  template <class M> FactorPreconditioner& compute(const M&) { return *this; }
  template <class R> Eigen::VectorXd solve(const R& b) const { return lu_->solve(Eigen::VectorXd(b)); }
  Eigen::ComputationInfo info() const { return lu_ ? Eigen::Success : Eigen::InvalidInput; }

 private:
  const SparseLu* lu_ = nullptr;
};

/// The linear system of one mesh side of a patch: unknowns are the interior vertices.
class InteriorSystem {
 public:
  InteriorSystem(const MappedPatchSide& side, const SurfaceMesh& mesh, int n_boundary)
      : side_(side), mesh_(mesh), nb_(n_boundary), n_(static_cast<int>(side.vertices.size()) - n_boundary) {}

  int unknowns() const { return n_; }

  /// Directed weights (i -> j, i interior) of a method, summed over the faces beside each edge.
  /// force_general: treat the system as non-symmetric (weights will be reweighted per edge).
  void build_weights(MappingMethod method, bool force_general = false) {
    std::vector<std::tuple<int, int, double>> contrib;
    auto p3 = [&](int l) { return mesh_.position(side_.vertices[static_cast<size_t>(l)]); };
    for (const auto& t : side_.triangles)
      for (int c = 0; c < 3; ++c) {
        const int i = t[static_cast<size_t>(c)], j = t[static_cast<size_t>((c + 1) % 3)],
                  k = t[static_cast<size_t>((c + 2) % 3)];
        if (i < nb_) continue;
        const Vec3 eij = p3(j) - p3(i), eik = p3(k) - p3(i);
        double wj = 1.0, wk = 1.0;
        switch (method) {
          case MappingMethod::kUniform: break;
          case MappingMethod::kMeanValue:
          case MappingMethod::kArea: {
            const double ht = half_tan(eij, eik);
            wj = ht / std::max(eij.norm(), 1e-300);
            wk = ht / std::max(eik.norm(), 1e-300);
            break;
          }
          case MappingMethod::kHarmonic: {
            // Edge ij is opposite the corner at k, edge ik opposite the corner at j.
            wj = 0.5 * cot(p3(i) - p3(k), p3(j) - p3(k));
            wk = 0.5 * cot(p3(i) - p3(j), p3(k) - p3(j));
            break;
          }
        }
        contrib.emplace_back(i, j, wj);
        contrib.emplace_back(i, k, wk);
      }
    std::sort(contrib.begin(), contrib.end(),
              [](const auto& a, const auto& b) { return std::tie(std::get<0>(a), std::get<1>(a)) < std::tie(std::get<0>(b), std::get<1>(b)); });
    from_.clear();
    to_.clear();
    base_.clear();
    for (const auto& [i, j, w] : contrib) {
      if (!from_.empty() && from_.back() == i && to_.back() == j) {
        base_.back() += w;
      } else {
        from_.push_back(i);
        to_.push_back(j);
        base_.push_back(w);
      }
    }
    if (method == MappingMethod::kMeanValue || method == MappingMethod::kArea) {
      // Keep every weight positive and finite: clamp to a tiny fraction of the row's largest.
      size_t r0 = 0;
      while (r0 < from_.size()) {
        size_t r1 = r0;
        double mx = 0;
        while (r1 < from_.size() && from_[r1] == from_[r0]) {
          if (std::isfinite(base_[r1])) mx = std::max(mx, base_[r1]);
          ++r1;
        }
        if (!(mx > 0)) mx = 1.0;
        for (size_t e = r0; e < r1; ++e)
          base_[e] = std::isfinite(base_[e]) ? std::clamp(base_[e], 1e-12 * mx, mx) : mx;
        r0 = r1;
      }
    }
    symmetric_ = !force_general && (method == MappingMethod::kUniform || method == MappingMethod::kHarmonic);
    build_pattern();
  }

  const std::vector<int>& from() const { return from_; }
  const std::vector<int>& to() const { return to_; }
  const std::vector<double>& base() const { return base_; }

  /// Solves for the interior positions with weights w (one per directed edge) and writes them
  /// into uv. Reuses the symbolic factorization between calls. With `iterative`, first tries
  /// BiCGSTAB preconditioned by the last factorization, started at the current uv; when that
  /// does not converge tightly it factorizes anew. Callers verify every result exactly.
  void solve(const std::vector<double>& w, std::vector<Vec2>& uv, const std::string& where,
             bool iterative = false) {
    std::fill(A_.valuePtr(), A_.valuePtr() + A_.nonZeros(), 0.0);
    Mat2 rhs = Mat2::Zero(n_, 2);
    std::vector<double> rowsum(static_cast<size_t>(n_), 0.0);
    for (size_t e = 0; e < w.size(); ++e) rowsum[static_cast<size_t>(from_[e] - nb_)] += w[e];
    for (size_t e = 0; e < w.size(); ++e) {
      const int r = from_[e] - nb_;
      // Non-symmetric systems are row-normalized (barycentric coordinates).
      const double we = symmetric_ ? w[e] : w[e] / rowsum[static_cast<size_t>(r)];
      A_.valuePtr()[diag_[static_cast<size_t>(r)]] += we;
      if (to_[e] >= nb_)
        A_.valuePtr()[slot_[e]] -= we;
      else
        rhs.row(r) += we * uv[static_cast<size_t>(to_[e])].transpose();
    }
    Mat2 x;
    if (symmetric_) {
      if (!ldlt_analyzed_) {
        ldlt_.analyzePattern(A_);
        ldlt_analyzed_ = true;
      }
      ldlt_.factorize(A_);
      if (ldlt_.info() != Eigen::Success)
        throw Error(ErrorCode::kMappingFailed, where + ": the linear system could not be factorized");
      x = ldlt_.solve(rhs);
      const Mat2 r = rhs - A_ * x;
      x += ldlt_.solve(r);
    } else {
      if (iterative && lu_factored_ && try_iterative(rhs, uv)) return;
      if (!lu_analyzed_) {
        lu_.analyzePattern(A_);
        lu_analyzed_ = true;
      }
      lu_.factorize(A_);
      lu_factored_ = lu_.info() == Eigen::Success;
      if (lu_.info() != Eigen::Success)
        throw Error(ErrorCode::kMappingFailed, where + ": the linear system could not be factorized");
      x = lu_.solve(rhs);
      const Mat2 r = rhs - A_ * x;
      x += lu_.solve(r);
    }
    for (int i = 0; i < n_; ++i) {
      if (!std::isfinite(x(i, 0)) || !std::isfinite(x(i, 1)))
        throw Error(ErrorCode::kMappingFailed, where + ": the solve gave a non-finite position");
      uv[static_cast<size_t>(nb_ + i)] = Vec2(x(i, 0), x(i, 1));
    }
  }

 private:
  bool try_iterative(const Mat2& rhs, std::vector<Vec2>& uv) {
    Eigen::BiCGSTAB<SpMat, FactorPreconditioner> it;
    it.preconditioner().set(&lu_);
    it.compute(A_);
    it.setTolerance(1e-14);
    it.setMaxIterations(12);
    Mat2 x(n_, 2);
    for (int c = 0; c < 2; ++c) {
      Eigen::VectorXd guess(n_);
      for (int i = 0; i < n_; ++i) guess[i] = uv[static_cast<size_t>(nb_ + i)][c];
      x.col(c) = it.solveWithGuess(rhs.col(c), guess);
      if (it.info() != Eigen::Success) return false;
    }
    for (int i = 0; i < n_; ++i) {
      if (!std::isfinite(x(i, 0)) || !std::isfinite(x(i, 1))) return false;
    }
    for (int i = 0; i < n_; ++i) uv[static_cast<size_t>(nb_ + i)] = Vec2(x(i, 0), x(i, 1));
    return true;
  }

  void build_pattern() {
    std::vector<Eigen::Triplet<double>> trip;
    for (int i = 0; i < n_; ++i) trip.emplace_back(i, i, 1.0);
    for (size_t e = 0; e < from_.size(); ++e)
      if (to_[e] >= nb_) trip.emplace_back(from_[e] - nb_, to_[e] - nb_, 1.0);
    A_.resize(n_, n_);
    A_.setFromTriplets(trip.begin(), trip.end());
    A_.makeCompressed();
    auto find = [&](int r, int c) {
      const int* inner = A_.innerIndexPtr();
      const int b = A_.outerIndexPtr()[c], e = A_.outerIndexPtr()[c + 1];
      const int* it = std::lower_bound(inner + b, inner + e, r);
      return static_cast<int>(it - inner);
    };
    diag_.resize(static_cast<size_t>(n_));
    for (int i = 0; i < n_; ++i) diag_[static_cast<size_t>(i)] = find(i, i);
    slot_.assign(from_.size(), -1);
    for (size_t e = 0; e < from_.size(); ++e)
      if (to_[e] >= nb_) slot_[e] = find(from_[e] - nb_, to_[e] - nb_);
    lu_analyzed_ = lu_factored_ = ldlt_analyzed_ = false;
  }

  const MappedPatchSide& side_;
  const SurfaceMesh& mesh_;
  int nb_, n_;
  std::vector<int> from_, to_;
  std::vector<double> base_;
  bool symmetric_ = false;
  SpMat A_;
  std::vector<int> diag_, slot_;
  SparseLu lu_;
  Eigen::SimplicialLDLT<SpMat> ldlt_;
  bool lu_analyzed_ = false, lu_factored_ = false, ldlt_analyzed_ = false;
};

int count_flips(const MappedPatchSide& s) {
  int flips = 0;
  for (const auto& t : s.triangles)
    if (orientation_2d(s.uv[static_cast<size_t>(t[0])], s.uv[static_cast<size_t>(t[1])],
                       s.uv[static_cast<size_t>(t[2])]) <= 0)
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

/// Maps one mesh's half of a patch.
MappedPatchSide map_side(const SurfaceMesh& mesh, const std::vector<Face>& faces,
                         const std::vector<BoundaryEntry>& loop, const std::vector<Vec2>& corners,
                         const std::vector<PolygonSide>& sides, const MappingOptions& opt, int patch,
                         char mesh_name, PatchMapStats& stats) {
  const std::string at = where(patch, mesh_name);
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

  InteriorSystem sys(s, mesh, nb);
  if (sys.unknowns() > 0) {
    MappingMethod base_method = opt.method;
    sys.build_weights(base_method);
    sys.solve(sys.base(), s.uv, at);
    int flips = count_flips(s);
    if (flips > 0 && base_method == MappingMethod::kArea) {
      // Mean-value weights of a nearly degenerate patch can be too skewed for double
      // precision; the area mapping then starts from Tutte's weights instead.
      sys.build_weights(MappingMethod::kUniform, /*force_general=*/true);
      sys.solve(sys.base(), s.uv, at);
      flips = count_flips(s);
      stats.started_from_uniform = true;
    }
    if (flips > 0) {
      if (base_method == MappingMethod::kHarmonic)
        throw Error(ErrorCode::kMappingFailed,
                    at + ": the harmonic map inverts " + std::to_string(flips) +
                        " triangles (negative cotangent weights); use mapping area or mean_value",
                    {{"patch", patch}, {"flips", flips}});
      throw Error(ErrorCode::kMappingFailed,
                  at + ": the " + std::string(mapping_method_name(base_method)) + " map has " +
                      std::to_string(flips) + " inverted or zero-area triangles (numerical failure)",
                  {{"patch", patch}, {"flips", flips}});
    }
    if (base_method == MappingMethod::kArea) {
      // Iterative reweighting: a vertex whose surrounding triangles are too large in the plane
      // (relative to their 3D share) attracts its neighbours more strongly. Every weight stays
      // a positive multiple of its mean-value weight, so every iterate is a bijection in exact
      // arithmetic; iterates that still flip numerically, or do not improve, are rejected and
      // the step shrinks. The best iterate is kept.
      const std::vector<double>& base = sys.base();
      std::vector<double> factor(base.size(), 1.0), trial_factor(base.size()), w(base.size());
      std::vector<Vec2> best_uv = s.uv, trial_uv = s.uv;
      double best = rms(log_area_ratios(mesh, s));
      std::vector<double> a3(s.triangles.size());
      for (size_t f = 0; f < s.triangles.size(); ++f) a3[f] = mesh.face_area(s.faces[f]);
      double step = opt.area_exponent;
      int accepted = 0;
      for (int it = 0; it < opt.area_iterations && step > 0.02; ++it) {
        const std::vector<double> lr = [&] {
          std::swap(s.uv, best_uv);
          auto r = log_area_ratios(mesh, s);
          std::swap(s.uv, best_uv);
          return r;
        }();
        std::vector<double> vnum(s.vertices.size(), 0.0), vden(s.vertices.size(), 0.0);
        for (size_t f = 0; f < s.triangles.size(); ++f) {
          if (std::isnan(lr[f])) continue;
          for (int v : s.triangles[f]) {
            vnum[static_cast<size_t>(v)] += a3[f] * lr[f];
            vden[static_cast<size_t>(v)] += a3[f];
          }
        }
        for (size_t e = 0; e < base.size(); ++e) {
          const size_t j = static_cast<size_t>(sys.to()[e]);
          const double l = vden[j] > 0 ? vnum[j] / vden[j] : 0.0;
          trial_factor[e] = std::clamp(factor[e] * std::exp(step * std::clamp(l, -3.0, 3.0)), 1e-4, 1e4);
          w[e] = base[e] * trial_factor[e];
        }
        trial_uv = best_uv;
        sys.solve(w, trial_uv, at, /*iterative=*/true);
        std::swap(s.uv, trial_uv);
        const bool ok = count_flips(s) == 0;
        const double dist = ok ? rms(log_area_ratios(mesh, s)) : 0.0;
        std::swap(s.uv, trial_uv);
        if (ok && dist < best) {
          const bool small_gain = dist > best * (1.0 - opt.area_tolerance);
          best = dist;
          best_uv = trial_uv;
          factor = trial_factor;
          ++accepted;
          if (small_gain) break;
        } else {
          step *= 0.5;
        }
      }
      s.uv = best_uv;
      stats.iterations = accepted;
    }
  }
  const int iterations = stats.iterations;
  const bool from_uniform = stats.started_from_uniform;
  stats = mapping_stats(mesh, s);
  stats.iterations = iterations;
  stats.started_from_uniform = from_uniform;
  if (stats.flips > 0)
    throw Error(ErrorCode::kMappingFailed,
                at + ": " + std::to_string(stats.flips) + " inverted or zero-area triangles in the plane",
                {{"patch", patch}, {"flips", stats.flips}});
  return s;
}

}  // namespace

PatchMapStats mapping_stats(const SurfaceMesh& mesh, const MappedPatchSide& side) {
  PatchMapStats st;
  st.flips = count_flips(side);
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
