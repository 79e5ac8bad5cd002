// Edge tracing of the planar overlay: every vertex of one triangulation located in the other,
// every interior edge traced through it by a straight walk (see overlay.h for the method).

#include <algorithm>
#include <array>
#include <cstdio>
#include <deque>
#include <string>

#include "planar_overlay_internal.h"
#include "polymorph/overlay/predicates.h"

namespace polymorph::overlay::detail {
namespace {

// With p, q, r collinear and q != p: does r lie on the ray from p through q (r != p)?
bool same_direction(const Vec2& p, const Vec2& q, const Vec2& r) {
  const int ax = q.x() != p.x() ? 0 : 1;
  if (r[ax] == p[ax]) return false;
  return (q[ax] > p[ax]) == (r[ax] > p[ax]);
}

// With p, w, q collinear and p != w: does q lie strictly between p and w?
bool strictly_between(const Vec2& p, const Vec2& w, const Vec2& q) {
  const int ax = w.x() != p.x() ? 0 : 1;
  const double lo = std::min(p[ax], w[ax]), hi = std::max(p[ax], w[ax]);
  return q[ax] > lo && q[ax] < hi;
}

// Straight walk of segment p -> q through T from location `start` of p. The walk ends at the
// location of q: `target` when q's location is known symbolically (a polygon-side point),
// else found with exact tests on q. It is at a vertex or in a face (`cur`); each step returns
// true when the walk has ended (its last point pushed onto tr.pts).
class Walk {
 public:
  Walk(const Tri2& T, const Vec2& p, const Vec2& q, Loc start, Loc target, long& steps, Trace& tr)
      : T_(T), p_(p), q_(q), start_(start), target_(target), symbolic_(target.kind != Loc::kNone), steps_(steps), tr_(tr) {}

  void run() {
    tr_.pts.clear();
    tr_.med.clear();
    tr_.pts.push_back(start_);
    if (begin()) return;
    const long max_steps = 4L * (static_cast<long>(T_.tri.size()) + T_.n_vertices) + 16;
    long local_steps = 0;
    for (;;) {
      if (++local_steps > max_steps) lost("does not terminate");
      if (at_vertex_ ? step_at_vertex() : step_in_face()) return;
    }
  }

 private:
  [[noreturn]] void lost(const std::string& why) const {
    fail(T_.name + ": walk of segment (" + std::to_string(p_.x()) + ", " + std::to_string(p_.y()) + ") -> (" +
         std::to_string(q_.x()) + ", " + std::to_string(q_.y()) + ") " + why);
  }

  void enter_face(int f) {
    at_vertex_ = false;
    cur_ = f;
    tr_.med.push_back({f, -1, -1});
  }
  void reach_vertex(int v) {
    at_vertex_ = true;
    cur_ = v;
  }

  // Overlap along edge e from vertex v; returns true when the walk ended inside the edge.
  bool run_along(int e, int v) {
    tr_.med.push_back({-1, e, v});
    const int w = T_.other(e, v);
    if (symbolic_ ? target_ == Loc{Loc::kEdge, e} : strictly_between(T_.p(v), T_.p(w), q_)) {
      tr_.pts.push_back({Loc::kEdge, e});
      return true;
    }
    tr_.pts.push_back({Loc::kVertex, w});
    cur_ = w;
    return false;
  }

  bool begin() {
    if (start_.kind == Loc::kFace) {
      enter_face(start_.id);
      return false;
    }
    if (start_.kind == Loc::kVertex) {
      reach_vertex(start_.id);
      return false;
    }
    if (start_.kind == Loc::kEdge) return begin_on_edge(start_.id);
    lost("has no start location");
  }

  // p inside edge e: into the face on q's side, or along the edge when q is on its line.
  bool begin_on_edge(int e) {
    const auto& E = T_.ev[static_cast<size_t>(e)];
    if (T_.boundary_edge(e)) {
      enter_face(T_.ef[static_cast<size_t>(e)][0]);
      return false;
    }
    const int o = orient2d(T_.p(E[0]), T_.p(E[1]), q_);
    if (o != 0) {
      enter_face(T_.ef[static_cast<size_t>(e)][o > 0 ? 0 : 1]);
      return false;
    }
    // Along the edge, toward the end q lies beyond: q is on the ray p -> E[1] iff it is on
    // the same side of p as E[1] along an axis the edge is not constant in.
    const int ax = T_.p(E[1]).x() != T_.p(E[0]).x() ? 0 : 1;
    const bool to_e1 = (q_[ax] > p_[ax]) == (T_.p(E[1])[ax] > T_.p(E[0])[ax]);
    const int w = to_e1 ? E[1] : E[0];
    const int v = to_e1 ? E[0] : E[1];
    tr_.med.push_back({-1, e, v});
    if (symbolic_ ? target_ == Loc{Loc::kEdge, e} : strictly_between(p_, T_.p(w), q_)) {
      tr_.pts.push_back({Loc::kEdge, e});
      steps_ += 1;
      return true;
    }
    tr_.pts.push_back({Loc::kVertex, w});
    reach_vertex(w);
    return false;
  }

  // At vertex cur: done when it is q's, else into the incident face that contains the
  // direction to q, or along the incident edge pointing at q.
  bool step_at_vertex() {
    const int v = cur_;
    if (symbolic_ ? target_ == Loc{Loc::kVertex, v} : q_ == T_.p(v)) return true;
    const Vec2& V = T_.p(v);
    for (int i = T_.vt_off[static_cast<size_t>(v)]; i < T_.vt_off[static_cast<size_t>(v) + 1]; ++i) {
      const int f = T_.vt[static_cast<size_t>(i)];
      const auto& tri = T_.tri[static_cast<size_t>(f)];
      const int k = tri[0] == v ? 0 : (tri[1] == v ? 1 : 2);
      const int v1 = tri[static_cast<size_t>((k + 1) % 3)], v2 = tri[static_cast<size_t>((k + 2) % 3)];
      const int o1 = orient2d(V, T_.p(v1), q_);
      const int o2 = orient2d(V, T_.p(v2), q_);
      int along = -1;  // the edge of f from v that points at q
      if (o1 > 0 && o2 < 0) {
        enter_face(f);
      } else if (o1 == 0 && same_direction(V, T_.p(v1), q_)) {
        along = T_.te[static_cast<size_t>(f)][static_cast<size_t>(k)];
      } else if (o2 == 0 && same_direction(V, T_.p(v2), q_)) {
        along = T_.te[static_cast<size_t>(f)][static_cast<size_t>((k + 2) % 3)];
      } else {
        continue;
      }
      if (along >= 0 && run_along(along, v)) return true;
      ++steps_;
      return false;
    }
    lost("leaves the polygon at vertex " + std::to_string(v));
  }

  // In face cur: done when it holds q's location, else out through the edge or the vertex
  // where the segment leaves it.
  bool step_in_face() {
    const int f = cur_;
    ++steps_;
    if (symbolic_ ? reaches_target(f) : holds_end(f)) return true;
    leave_face(f);
    return false;
  }

  // Does face f hold (or touch) the symbolic target? Pushes it when so.
  bool reaches_target(int f) {
    const auto& tri = T_.tri[static_cast<size_t>(f)];
    bool hit = false;
    if (target_.kind == Loc::kFace) hit = target_.id == f;
    if (target_.kind == Loc::kVertex) hit = tri[0] == target_.id || tri[1] == target_.id || tri[2] == target_.id;
    if (target_.kind == Loc::kEdge) {
      const auto& E = T_.te[static_cast<size_t>(f)];
      hit = E[0] == target_.id || E[1] == target_.id || E[2] == target_.id;
    }
    if (hit) tr_.pts.push_back(target_);
    return hit;
  }

  // Does the closed face f contain q? Pushes q's location (face, edge or corner) when so.
  bool holds_end(int f) {
    const auto& tri = T_.tri[static_cast<size_t>(f)];
    std::array<int, 3> o{};
    for (int k = 0; k < 3; ++k)
      o[static_cast<size_t>(k)] = orient2d(T_.p(tri[static_cast<size_t>(k)]), T_.p(tri[static_cast<size_t>((k + 1) % 3)]), q_);
    if (!(o[0] >= 0 && o[1] >= 0 && o[2] >= 0)) return false;
    const int zeros = (o[0] == 0) + (o[1] == 0) + (o[2] == 0);
    if (zeros == 0) {
      tr_.pts.push_back({Loc::kFace, f});
    } else if (zeros == 1) {
      const int k = o[0] == 0 ? 0 : (o[1] == 0 ? 1 : 2);
      tr_.pts.push_back({Loc::kEdge, T_.te[static_cast<size_t>(f)][static_cast<size_t>(k)]});
    } else {
      // Two edges vanish: q is their common corner.
      int k = 0;
      for (int j = 0; j < 3; ++j)
        if (o[static_cast<size_t>(j)] == 0 && o[static_cast<size_t>((j + 1) % 3)] == 0) k = (j + 1) % 3;
      tr_.pts.push_back({Loc::kVertex, tri[static_cast<size_t>(k)]});
    }
    return true;
  }

  void leave_face(int f) {
    const auto& tri = T_.tri[static_cast<size_t>(f)];
    std::array<int, 3> sg{};
    for (int k = 0; k < 3; ++k) sg[static_cast<size_t>(k)] = orient2d(p_, q_, T_.p(tri[static_cast<size_t>(k)]));
    for (int k = 0; k < 3; ++k) {
      const int s0 = sg[static_cast<size_t>(k)], s1 = sg[static_cast<size_t>((k + 1) % 3)], sm = sg[static_cast<size_t>((k + 2) % 3)];
      if (s0 < 0 && s1 > 0) {
        const int e = T_.te[static_cast<size_t>(f)][static_cast<size_t>(k)];
        const auto& F = T_.ef[static_cast<size_t>(e)];
        const int g = F[0] == f ? F[1] : F[0];
        if (g < 0) lost("leaves the polygon through edge (" + std::to_string(T_.ev[static_cast<size_t>(e)][0]) + ", " +
                        std::to_string(T_.ev[static_cast<size_t>(e)][1]) + ")");
        tr_.pts.push_back({Loc::kCross, e});
        tr_.med.push_back({g, -1, -1});
        cur_ = g;
        return;
      }
      if (s0 == 0 && sm < 0 && s1 > 0) {
        tr_.pts.push_back({Loc::kVertex, tri[static_cast<size_t>(k)]});
        reach_vertex(tri[static_cast<size_t>(k)]);
        return;
      }
    }
    lost_in_face(f, sg);
  }

  [[noreturn]] void lost_in_face(int f, const std::array<int, 3>& sg) const {
    const auto& tri = T_.tri[static_cast<size_t>(f)];
    std::string info;
    for (int k = 0; k < 3; ++k) {
      const Vec2& x = T_.p(tri[static_cast<size_t>(k)]);
      char buf[160];
      std::snprintf(buf, sizeof buf, " v%d(%.17g, %.17g) s=%d", tri[static_cast<size_t>(k)], x.x(), x.y(), sg[static_cast<size_t>(k)]);
      info += buf;
    }
    char buf[200];
    std::snprintf(buf, sizeof buf, " start kind %d id %d target kind %d id %d p (%.17g, %.17g) q (%.17g, %.17g)", start_.kind,
                  start_.id, target_.kind, target_.id, p_.x(), p_.y(), q_.x(), q_.y());
    lost("is lost in triangle " + std::to_string(f) + ":" + info + buf);
  }

  const Tri2& T_;
  const Vec2& p_;
  const Vec2& q_;
  const Loc start_, target_;
  const bool symbolic_;
  long& steps_;
  Trace& tr_;
  bool at_vertex_ = false;
  int cur_ = -1;
};

// Do boundary vertices u and w lie on one polygon side (a corner ends the previous side too)?
bool on_common_side(const Tri2& S, int u, int w) {
  const int su = S.side[static_cast<size_t>(u)], sw = S.side[static_cast<size_t>(w)];
  const int n = S.n_sides;
  if (su == sw) return true;
  if (S.corner[static_cast<size_t>(w)] && (sw + n - 1) % n == su) return true;
  if (S.corner[static_cast<size_t>(u)] && (su + n - 1) % n == sw) return true;
  return false;
}

}  // namespace

// In breadth-first order from the (symbolically located) boundary.
Traces trace_all(const Tri2& S, const Tri2& T, std::vector<Loc>& loc, long& steps) {
  Traces traces;
  traces.edge.reserve(S.ev.size());
  traces.from.reserve(S.ev.size());
  traces.pts_off.reserve(S.ev.size() + 1);
  traces.med_off.reserve(S.ev.size() + 1);
  traces.pts.reserve(3 * S.ev.size());
  traces.med.reserve(2 * S.ev.size());
  Trace tr;
  std::vector<char> done(S.ev.size(), 0);
  std::deque<int> queue;
  for (int v = 0; v < S.n_vertices; ++v)
    if (S.side[static_cast<size_t>(v)] >= 0) queue.push_back(v);
  while (!queue.empty()) {
    const int u = queue.front();
    queue.pop_front();
    for (int i = S.ve_off[static_cast<size_t>(u)]; i < S.ve_off[static_cast<size_t>(u) + 1]; ++i) {
      const int e = S.ve[static_cast<size_t>(i)];
      if (done[static_cast<size_t>(e)] || S.boundary_edge(e)) continue;
      done[static_cast<size_t>(e)] = 1;
      const int w = S.other(e, u);
      const bool w_boundary = S.side[static_cast<size_t>(w)] >= 0;
      if (w_boundary && S.side[static_cast<size_t>(u)] >= 0 && on_common_side(S, u, w))
        fail(S.name + ": interior edge (" + std::to_string(u) + ", " + std::to_string(w) +
             ") joins two points of one polygon side (the mapping must split it)");
      Walk(T, S.p(u), S.p(w), loc[static_cast<size_t>(u)], w_boundary ? loc[static_cast<size_t>(w)] : Loc{}, steps, tr).run();
      tr.edge = e;
      tr.from = u;
      const Loc end = tr.pts.back();
      if (loc[static_cast<size_t>(w)].kind == Loc::kNone) {
        const bool on_border = (end.kind == Loc::kVertex && T.side[static_cast<size_t>(end.id)] >= 0) ||
                               (end.kind == Loc::kEdge && T.boundary_edge(end.id));
        if (on_border)
          fail(S.name + ": interior vertex " + std::to_string(w) + " lies on the polygon border of the other mesh");
        loc[static_cast<size_t>(w)] = end;
        queue.push_back(w);
      } else if (!(loc[static_cast<size_t>(w)] == end)) {
        fail(S.name + ": vertex " + std::to_string(w) + " is located inconsistently by two of its edges");
      }
      traces.append(tr);
    }
  }
  for (int v = 0; v < S.n_vertices; ++v)
    if (loc[static_cast<size_t>(v)].kind == Loc::kNone)
      fail(S.name + ": vertex " + std::to_string(v) + " is not connected to the boundary");
  return traces;
}

}  // namespace polymorph::overlay::detail
