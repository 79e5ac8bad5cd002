// Orientation: a static floating-point filter (Shewchuk's first error bound) and, when the
// filter cannot decide, an exact evaluation. The determinant expands into six products of
// input doubles; each product is exactly hi + lo (fma), and the twelve terms are summed into
// a non-overlapping expansion whose most significant component carries the exact sign.

#include "polymorph/overlay/predicates.h"

#include <array>
#include <cmath>

namespace polymorph::overlay {
namespace {

// a + b = s + e exactly (Knuth's two-sum).
inline void two_sum(double a, double b, double& s, double& e) {
  s = a + b;
  const double bv = s - a;
  const double av = s - bv;
  e = (a - av) + (b - bv);
}

int exact_sign(const Vec2& p, const Vec2& q, const Vec2& r) {
  // det = qx*ry - qx*py - px*ry - qy*rx + qy*px + py*rx   (the px*py terms cancel)
  const std::array<std::array<double, 3>, 6> prods = {{
      {q.x(), r.y(), 1.0},
      {q.x(), p.y(), -1.0},
      {p.x(), r.y(), -1.0},
      {q.y(), r.x(), -1.0},
      {q.y(), p.x(), 1.0},
      {p.y(), r.x(), 1.0},
  }};
  std::array<double, 12> terms{};
  size_t n_terms = 0;
  for (const auto& pr : prods) {
    const double a = pr[0] * pr[2], b = pr[1];
    const double hi = a * b;
    const double lo = std::fma(a, b, -hi);
    terms[n_terms++] = hi;
    terms[n_terms++] = lo;
  }
  // Grow a non-overlapping expansion (increasing magnitude) term by term.
  std::array<double, 13> e{};
  size_t n = 0;
  for (size_t k = 0; k < n_terms; ++k) {
    double q_acc = terms[k];
    size_t m = 0;
    for (size_t i = 0; i < n; ++i) {
      double s, err;
      two_sum(q_acc, e[i], s, err);
      if (err != 0.0) e[m++] = err;
      q_acc = s;
    }
    if (q_acc != 0.0) e[m++] = q_acc;
    n = m;
  }
  for (size_t i = n; i-- > 0;)
    if (e[i] != 0.0) return e[i] > 0 ? 1 : -1;
  return 0;
}

}  // namespace

int orient2d(const Vec2& p, const Vec2& q, const Vec2& r) {
  const double l = (q.x() - p.x()) * (r.y() - p.y());
  const double rr = (q.y() - p.y()) * (r.x() - p.x());
  const double det = l - rr;
  constexpr double kEps = 0x1p-53;
  constexpr double kBound = (3.0 + 16.0 * kEps) * kEps;
  const double bound = kBound * (std::abs(l) + std::abs(rr));
  if (det > bound) return 1;
  if (-det > bound) return -1;
  if (l == 0.0 && rr == 0.0) {
    // Both products vanish: exact only if the differences were exact; fall through otherwise.
    if ((q.x() == p.x() || r.y() == p.y()) && (q.y() == p.y() || r.x() == p.x())) return 0;
  }
  return exact_sign(p, q, r);
}

}  // namespace polymorph::overlay
