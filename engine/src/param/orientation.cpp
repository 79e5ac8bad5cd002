// Exact orientation predicate (CGAL's filtered predicates: interval arithmetic first, exact
// arithmetic when the sign is uncertain).

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include "polymorph/param/map_patches.h"

namespace polymorph {

int orientation_2d(const Vec2& p, const Vec2& q, const Vec2& r) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  const auto o = CGAL::orientation(K::Point_2(p.x(), p.y()), K::Point_2(q.x(), q.y()), K::Point_2(r.x(), r.y()));
  return o == CGAL::LEFT_TURN ? 1 : (o == CGAL::RIGHT_TURN ? -1 : 0);
}

}  // namespace polymorph
