// The input triangulations of the planar overlay: one mesh's half of a patch map with its
// edge and incidence tables, validated, its border snapped onto the polygon sides.

#include <string>

#include "planar_overlay_internal.h"
#include "polymorph/overlay/predicates.h"
#include "polymorph/param/polygon_border.h"

namespace polymorph::overlay::detail {

void fail(const std::string& msg) { throw Error(ErrorCode::kOverlayFailed, msg); }

namespace {

// Snaps every boundary vertex onto its side by its chain parameter (corners onto the corner).
void snap_boundary(Tri2& T, const PatchMap& map, const MappedPatchSide& side, int snap_bits) {
  const int n = T.n_vertices;
  const int n_sides = T.n_sides;
  const size_t nb = side.boundary.size();
  int prev_side = -1;
  double prev_s = -1.0;
  for (size_t k = 0; k < nb; ++k) {
    const int v = side.boundary[k];
    const int sd = side.boundary_side[k];
    if (v < 0 || v >= n) fail(T.name + ": boundary entry " + std::to_string(k) + " is not a vertex");
    if (sd < 0 || sd >= n_sides) fail(T.name + ": boundary entry " + std::to_string(k) + " has side " + std::to_string(sd));
    if (T.side[static_cast<size_t>(v)] >= 0) fail(T.name + ": vertex " + std::to_string(v) + " appears twice on the boundary");
    const bool is_corner = sd != prev_side;
    if (is_corner && sd != prev_side + 1) fail(T.name + ": boundary skips polygon side " + std::to_string(prev_side + 1));
    const double t = side.boundary_chain_t[k];
    const PolygonSide& ps = map.sides[static_cast<size_t>(sd)];
    double s = is_corner ? 0.0 : border::side_param(ps, t);
    if (!is_corner && !(s > prev_s && s < 1.0))
      fail(T.name + ": boundary vertex " + std::to_string(v) + " (entry " + std::to_string(k) + ") is out of order on side " +
           std::to_string(sd) + " (parameter " + std::to_string(t) + ")");
    const Vec2 snapped = border::snapped_side_point(map, sd, s, is_corner, snap_bits);
    if ((snapped - side.uv[static_cast<size_t>(v)]).norm() > 1e-6)
      fail(T.name + ": boundary vertex " + std::to_string(v) + " is not on polygon side " + std::to_string(sd) +
           " at its chain parameter");
    T.uv[static_cast<size_t>(v)] = snapped;
    T.side[static_cast<size_t>(v)] = sd;
    T.s[static_cast<size_t>(v)] = s;
    T.t[static_cast<size_t>(v)] = t;
    T.corner[static_cast<size_t>(v)] = is_corner ? 1 : 0;
    prev_side = sd;
    prev_s = s;
  }
  if (prev_side != n_sides - 1) fail(T.name + ": boundary does not visit every polygon side");
  if (snap_bits > 0)
    for (int v = 0; v < n; ++v)
      if (T.side[static_cast<size_t>(v)] < 0) T.uv[static_cast<size_t>(v)] = border::snap(T.uv[static_cast<size_t>(v)], snap_bits);
}

// Edge table (endpoints, left / right faces, edges per triangle); checks that the border of the
// triangulation is exactly its boundary loop, counter-clockwise.
void build_edges(Tri2& T, const MappedPatchSide& side) {
  const int n = T.n_vertices;
  const size_t nt = T.tri.size();
  T.te.resize(nt);
  T.edge_of.reserve(nt * 2);
  for (size_t f = 0; f < nt; ++f) {
    const auto& tr = T.tri[f];
    for (int c : tr)
      if (c < 0 || c >= n) fail(T.name + ": triangle " + std::to_string(f) + " has an invalid vertex");
    for (int k = 0; k < 3; ++k) {
      const int u = tr[static_cast<size_t>(k)], w = tr[static_cast<size_t>((k + 1) % 3)];
      auto [it, inserted] = T.edge_of.try_emplace(pair_key(u, w), static_cast<int>(T.ev.size()));
      if (inserted) {
        T.ev.push_back({u, w});
        T.ef.push_back({static_cast<int>(f), -1});
      } else {
        auto& E = T.ev[static_cast<size_t>(it->second)];
        auto& F = T.ef[static_cast<size_t>(it->second)];
        if (E[0] != w || F[1] >= 0)
          fail(T.name + ": edge (" + std::to_string(u) + ", " + std::to_string(w) + ") of triangle " + std::to_string(f) +
               " is non-manifold or inconsistently oriented");
        F[1] = static_cast<int>(f);
      }
      T.te[f][static_cast<size_t>(k)] = it->second;
    }
  }
  const size_t nb = side.boundary.size();
  size_t n_boundary_edges = 0;
  for (size_t e = 0; e < T.ev.size(); ++e) {
    if (T.ef[e][1] >= 0) continue;
    ++n_boundary_edges;
    if (T.side[static_cast<size_t>(T.ev[e][0])] < 0 || T.side[static_cast<size_t>(T.ev[e][1])] < 0)
      fail(T.name + ": edge (" + std::to_string(T.ev[e][0]) + ", " + std::to_string(T.ev[e][1]) +
           ") is on the border of the triangulation but its vertices are not on the polygon");
  }
  if (n_boundary_edges != nb) fail(T.name + ": the triangulation's border is not its boundary loop");
  for (size_t k = 0; k < nb; ++k) {
    const int u = side.boundary[k], w = side.boundary[(k + 1) % nb];
    const int e = T.edge(u, w);
    if (e < 0 || !T.boundary_edge(e) || T.ev[static_cast<size_t>(e)][0] != u)
      fail(T.name + ": boundary loop step " + std::to_string(u) + " -> " + std::to_string(w) +
           " is not a counter-clockwise border edge");
  }
}

// Incident triangles and edges per vertex (CSR); checks that T is a disk.
void build_incidences(Tri2& T) {
  const int n = T.n_vertices;
  const size_t nt = T.tri.size();
  T.vt_off.assign(static_cast<size_t>(n) + 1, 0);
  for (const auto& tr : T.tri)
    for (int c : tr) ++T.vt_off[static_cast<size_t>(c) + 1];
  for (int v = 0; v < n; ++v) T.vt_off[static_cast<size_t>(v) + 1] += T.vt_off[static_cast<size_t>(v)];
  T.vt.resize(static_cast<size_t>(T.vt_off.back()));
  {
    std::vector<int> fill(T.vt_off.begin(), T.vt_off.end() - 1);
    for (size_t f = 0; f < nt; ++f)
      for (int c : T.tri[f]) T.vt[static_cast<size_t>(fill[static_cast<size_t>(c)]++)] = static_cast<int>(f);
  }
  T.ve_off.assign(static_cast<size_t>(n) + 1, 0);
  for (const auto& E : T.ev) {
    ++T.ve_off[static_cast<size_t>(E[0]) + 1];
    ++T.ve_off[static_cast<size_t>(E[1]) + 1];
  }
  for (int v = 0; v < n; ++v) T.ve_off[static_cast<size_t>(v) + 1] += T.ve_off[static_cast<size_t>(v)];
  T.ve.resize(static_cast<size_t>(T.ve_off.back()));
  {
    std::vector<int> fill(T.ve_off.begin(), T.ve_off.end() - 1);
    for (size_t e = 0; e < T.ev.size(); ++e)
      for (int c : T.ev[e]) T.ve[static_cast<size_t>(fill[static_cast<size_t>(c)]++)] = static_cast<int>(e);
  }
  for (int v = 0; v < n; ++v)
    if (T.vt_off[static_cast<size_t>(v)] == T.vt_off[static_cast<size_t>(v) + 1])
      fail(T.name + ": vertex " + std::to_string(v) + " is in no triangle");
  // Euler check: a disk has V - E + F = 1.
  if (static_cast<long>(n) - static_cast<long>(T.ev.size()) + static_cast<long>(nt) != 1)
    fail(T.name + ": the triangulation is not a disk");
}

}  // namespace

Tri2 build_tri(const PatchMap& map, const MappedPatchSide& side, const char* which, int snap_bits) {
  Tri2 T;
  T.name = "patch " + std::to_string(map.patch) + " mesh " + which;
  const int n = static_cast<int>(side.uv.size());
  T.n_vertices = n;
  T.n_sides = static_cast<int>(map.corners.size());
  if (n < 3 || side.triangles.empty()) fail(T.name + ": empty triangulation");
  if (side.boundary.size() < 3 || side.boundary_side.size() != side.boundary.size() ||
      side.boundary_chain_t.size() != side.boundary.size())
    fail(T.name + ": boundary arrays have inconsistent sizes");
  const int n_sides = static_cast<int>(map.corners.size());
  if (n_sides < 3 || map.sides.size() != map.corners.size()) fail(T.name + ": polygon needs at least 3 corners and one side per corner");
  T.uv = side.uv;
  T.tri = side.triangles;
  T.side.assign(static_cast<size_t>(n), -1);
  T.s.assign(static_cast<size_t>(n), 0.0);
  T.t.assign(static_cast<size_t>(n), 0.0);
  T.corner.assign(static_cast<size_t>(n), 0);
  snap_boundary(T, map, side, snap_bits);
  build_edges(T, side);
  build_incidences(T);
  return T;
}

void check_triangles(const Tri2& T) {
  for (size_t f = 0; f < T.tri.size(); ++f) {
    const auto& tr = T.tri[f];
    if (orient2d(T.p(tr[0]), T.p(tr[1]), T.p(tr[2])) <= 0)
      fail(T.name + ": triangle " + std::to_string(f) + " is inverted or has zero area in the polygon");
  }
}

}  // namespace polymorph::overlay::detail
