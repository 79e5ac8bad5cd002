#pragma once
// Points of a patch map's polygon border, as the overlay computes them: the map (param) and
// the overlay consumer both need the very same doubles (alignment puts points exactly on edges
// that end at the border), so the one definition lives here, below both.

#include <cmath>

#include "polymorph/param/patch_map.h"

namespace polymorph {

namespace border {

/// Parameter in [0, 1] along polygon side `ps` of chain parameter t.
inline double side_param(const PolygonSide& ps, double t) {
  const double len = ps.t1 - ps.t0;
  return ps.reversed ? (ps.t1 - t) / len : (t - ps.t0) / len;
}

/// Rounds to a multiple of 2^-bits (bits 0: unchanged). Multiples of 2^-bits stay fixed under
/// every finer grid.
inline Vec2 snap(const Vec2& p, int bits) {
  if (bits <= 0) return p;
  return Vec2(std::ldexp(std::nearbyint(std::ldexp(p.x(), bits)), -bits),
              std::ldexp(std::nearbyint(std::ldexp(p.y(), bits)), -bits));
}

/// Point at position s in [0, 1) along polygon side `sd` (its first corner when `is_corner`),
/// on the 2^-snap_bits grid: the corners are snapped first, then the point between them.
inline Vec2 snapped_side_point(const PatchMap& map, int sd, double s, bool is_corner, int snap_bits) {
  const size_t n_sides = map.corners.size();
  const Vec2 c0 = snap(map.corners[static_cast<size_t>(sd)], snap_bits);
  const Vec2 c1 = snap(map.corners[(static_cast<size_t>(sd) + 1) % n_sides], snap_bits);
  return is_corner ? c0 : snap(Vec2(c0 + s * (c1 - c0)), snap_bits);
}

}  // namespace border

/// Point of polygon side `side` at chain parameter t (the position every boundary vertex of
/// both inputs is snapped to, so equal parameters give identical points).
Vec2 side_point(const PatchMap& map, int side, double t);

/// Where overlay_patch puts a border vertex (polygon side `side`, chain parameter t, a corner
/// or not) when it snaps to the 2^-snap_bits grid: identical doubles (alignment uses it to put
/// points exactly on edges that end at the border).
Vec2 overlay_border_point(const PatchMap& map, int side, double t, bool corner, int snap_bits);

}  // namespace polymorph
