// Points of a patch map's polygon border (see polygon_border.h).

#include "polymorph/param/polygon_border.h"

#include <algorithm>

namespace polymorph {

Vec2 side_point(const PatchMap& map, int side, double t) {
  const size_t n = map.corners.size();
  const auto& ps = map.sides[static_cast<size_t>(side)];
  const Vec2& c0 = map.corners[static_cast<size_t>(side)];
  const Vec2& c1 = map.corners[(static_cast<size_t>(side) + 1) % n];
  const double s = border::side_param(ps, t);
  return s == 0.0 ? c0 : Vec2(c0 + s * (c1 - c0));
}

Vec2 overlay_border_point(const PatchMap& map, int side, double t, bool corner, int snap_bits) {
  return border::snapped_side_point(map, side, corner ? 0.0 : border::side_param(map.sides[static_cast<size_t>(side)], t), corner,
                                    std::clamp(snap_bits, 0, 60));
}

}  // namespace polymorph
