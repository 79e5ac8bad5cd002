#pragma once
// Exact geometric predicates on double coordinates (floating-point filter + exact fallback).

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::overlay {

/// Exact sign of det[q - p, r - p]: +1 when p, q, r turn counter-clockwise, -1 clockwise,
/// 0 when they are collinear (exactly, for the given doubles).
int orient2d(const Vec2& p, const Vec2& q, const Vec2& r);

/// The same determinant evaluated in floating point (for constructions, not decisions).
inline double orient2d_value(const Vec2& p, const Vec2& q, const Vec2& r) {
  return (q.x() - p.x()) * (r.y() - p.y()) - (q.y() - p.y()) * (r.x() - p.x());
}

}  // namespace polymorph::overlay
