#include "polymorph/morph/easing.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

#include "polymorph/core/error.h"

namespace polymorph::morph {
namespace {

// One coordinate of the cubic Bezier through 0, c1, c2, 1 at parameter s.
double bezier1(double c1, double c2, double s) {
  const double r = 1.0 - s;
  return 3.0 * r * r * s * c1 + 3.0 * r * s * s * c2 + s * s * s;
}
double bezier1_derivative(double c1, double c2, double s) {
  const double r = 1.0 - s;
  return 3.0 * r * r * c1 + 6.0 * r * s * (c2 - c1) + 3.0 * s * s * (1.0 - c2);
}

// Solves x(s) = x for s in [0, 1]; x(s) is monotone because x1, x2 lie in [0, 1].
double solve_bezier_x(double x1, double x2, double x) {
  double s = x;  // Newton from the identity guess, bisection as a safeguard
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 12; ++i) {
    const double fx = bezier1(x1, x2, s) - x;
    if (std::abs(fx) < 1e-14) return s;
    if (fx > 0) hi = s; else lo = s;
    const double d = bezier1_derivative(x1, x2, s);
    double next = d > 1e-12 ? s - fx / d : 0.5 * (lo + hi);
    if (next <= lo || next >= hi) next = 0.5 * (lo + hi);
    s = next;
  }
  for (int i = 0; i < 60 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (bezier1(x1, x2, mid) > x) hi = mid; else lo = mid;
    s = 0.5 * (lo + hi);
  }
  return s;
}

void check_unit(double v, const char* name, std::string_view text) {
  if (!(v >= 0.0 && v <= 1.0))
    throw Error(ErrorCode::kInvalidTrajectory,
                std::string("easing '") + std::string(text) + "': " + name + " = " + std::to_string(v) +
                    " must lie in [0, 1] (the timing curve must be monotone)");
}

}  // namespace

Easing Easing::cubic_bezier(double x1, double y1, double x2, double y2) {
  const std::string text = "cubic-bezier";
  check_unit(x1, "x1", text);
  check_unit(y1, "y1", text);
  check_unit(x2, "x2", text);
  check_unit(y2, "y2", text);
  Easing e;
  e.kind = Kind::kCubicBezier;
  e.x1 = x1;
  e.y1 = y1;
  e.x2 = x2;
  e.y2 = y2;
  return e;
}

double Easing::operator()(double u) const {
  if (!(u > 0.0)) return 0.0;  // also maps NaN to 0
  if (u >= 1.0) return 1.0;
  switch (kind) {
    case Kind::kLinear: return u;
    case Kind::kSmoothstep: return u * u * (3.0 - 2.0 * u);
    case Kind::kCubicBezier: return std::clamp(bezier1(y1, y2, solve_bezier_x(x1, x2, u)), 0.0, 1.0);
  }
  return u;
}

std::string Easing::to_string() const {
  switch (kind) {
    case Kind::kLinear: return "linear";
    case Kind::kSmoothstep: return "smoothstep";
    case Kind::kCubicBezier: {
      std::ostringstream os;
      os.precision(17);
      os << "cubic-bezier(" << x1 << ", " << y1 << ", " << x2 << ", " << y2 << ")";
      return os.str();
    }
  }
  return "linear";
}

Easing Easing::parse(std::string_view text) {
  std::string t;
  for (char c : text)
    if (!std::isspace(static_cast<unsigned char>(c))) t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (t == "linear") return Easing{};
  if (t == "smoothstep") {
    Easing e;
    e.kind = Kind::kSmoothstep;
    return e;
  }
  if (t == "ease") return cubic_bezier(0.25, 0.1, 0.25, 1.0);
  if (t == "ease-in") return cubic_bezier(0.42, 0.0, 1.0, 1.0);
  if (t == "ease-out") return cubic_bezier(0.0, 0.0, 0.58, 1.0);
  if (t == "ease-in-out") return cubic_bezier(0.42, 0.0, 0.58, 1.0);
  const std::string prefix = "cubic-bezier(";
  if (t.rfind(prefix, 0) == 0 && t.back() == ')') {
    std::string inner = t.substr(prefix.size(), t.size() - prefix.size() - 1);
    std::vector<double> v;
    size_t pos = 0;
    while (pos <= inner.size()) {
      size_t comma = inner.find(',', pos);
      if (comma == std::string::npos) comma = inner.size();
      const std::string item = inner.substr(pos, comma - pos);
      char* endp = nullptr;
      const double d = std::strtod(item.c_str(), &endp);
      if (item.empty() || endp != item.c_str() + item.size())
        throw Error(ErrorCode::kInvalidTrajectory, "easing '" + std::string(text) + "': '" + item + "' is not a number");
      v.push_back(d);
      pos = comma + 1;
    }
    if (v.size() != 4)
      throw Error(ErrorCode::kInvalidTrajectory,
                  "easing '" + std::string(text) + "': cubic-bezier needs 4 numbers, got " + std::to_string(v.size()));
    for (size_t i = 0; i < 4; ++i)
      check_unit(v[i], i == 0 ? "x1" : i == 1 ? "y1" : i == 2 ? "x2" : "y2", text);
    return cubic_bezier(v[0], v[1], v[2], v[3]);
  }
  throw Error(ErrorCode::kInvalidTrajectory,
              "unknown easing '" + std::string(text) +
                  "' (use linear, smoothstep, ease, ease-in, ease-out, ease-in-out or cubic-bezier(x1, y1, x2, y2))");
}

}  // namespace polymorph::morph
