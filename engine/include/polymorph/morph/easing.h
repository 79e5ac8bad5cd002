#pragma once
// Timing curves: map a vertex's normalized local time u in [0,1] to its Bezier parameter t.

#include <string>
#include <string_view>

namespace polymorph::morph {

/// A monotone timing curve with ease(0) = 0 and ease(1) = 1.
/// - linear:      t = u
/// - smoothstep:  t = 3u^2 - 2u^3
/// - cubic-bezier(x1, y1, x2, y2): the CSS timing function through (0,0), (x1,y1), (x2,y2), (1,1);
///   x1, x2 and y1, y2 must lie in [0, 1] (which keeps it monotone, so no overshoot).
struct Easing {
  enum class Kind { kLinear, kSmoothstep, kCubicBezier };
  Kind kind = Kind::kLinear;
  double x1 = 0.25, y1 = 0.1, x2 = 0.25, y2 = 1.0;  ///< control points (CSS `ease` by default)

  /// Evaluates the curve at u (clamped to [0, 1]).
  double operator()(double u) const;
  /// The CSS-like text: "linear", "smoothstep", "cubic-bezier(x1, y1, x2, y2)".
  std::string to_string() const;
  /// Parses "linear", "smoothstep", "ease", "ease-in", "ease-out", "ease-in-out" or
  /// "cubic-bezier(x1, y1, x2, y2)". \throw Error kInvalidTrajectory naming the text.
  static Easing parse(std::string_view text);
  static Easing cubic_bezier(double x1, double y1, double x2, double y2);
  bool operator==(const Easing&) const = default;
};

}  // namespace polymorph::morph
