// Preparing a Decomposition for mapping: chain parameters, extra polygon corners for patches
// with fewer than 3 chains, and splits of edges/triangles that would lie along one side.

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "boundary.h"
#include "polymorph/param/map_patches.h"

namespace polymorph {
namespace param_detail {

namespace {
std::string where(int p, char mesh_name) {
  return "patch " + std::to_string(p) + " (mesh " + std::string(1, mesh_name) + ")";
}
}  // namespace

std::vector<double> chain_parameters(const SurfaceMesh& mesh, const std::vector<Vertex>& path,
                                     const std::vector<double>& knots,
                                     const std::vector<int>& knot_index, int chain,
                                     char mesh_name) {
  std::vector<double> t(path.size(), 0.0);
  for (size_t k = 0; k + 1 < knots.size(); ++k) {
    const int i0 = knot_index[k], i1 = knot_index[k + 1];
    std::vector<double> cum(static_cast<size_t>(i1 - i0) + 1, 0.0);
    for (int i = i0; i < i1; ++i)
      cum[static_cast<size_t>(i - i0 + 1)] =
          cum[static_cast<size_t>(i - i0)] +
          (mesh.position(path[static_cast<size_t>(i + 1)]) - mesh.position(path[static_cast<size_t>(i)])).norm();
    const double len = cum.back();
    if (!(len > 0.0))
      throw Error(ErrorCode::kMappingFailed,
                  "chain " + std::to_string(chain) + " has zero length on mesh " +
                      std::string(1, mesh_name) + " between parameters " + std::to_string(knots[k]) +
                      " and " + std::to_string(knots[k + 1]));
    for (int i = i0; i < i1; ++i) {
      const double s = cum[static_cast<size_t>(i - i0)] / len;
      t[static_cast<size_t>(i)] = i == i0 ? knots[k] : knots[k] + s * (knots[k + 1] - knots[k]);
    }
  }
  t.back() = knots.back();
  // Parameters must increase strictly along the path (coincident chain vertices cannot be
  // placed on a polygon side).
  for (size_t i = 0; i + 1 < t.size(); ++i)
    if (!(t[i] < t[i + 1]))
      throw Error(ErrorCode::kMappingFailed, "chain " + std::to_string(chain) + " on mesh " +
                                                 std::string(1, mesh_name) + " has a zero-length edge at path vertex " +
                                                 std::to_string(i));
  return t;
}

PatchBoundary patch_boundary(const Decomposition& d, const MappingPlan& plan, int p) {
  const Patch& patch = d.patches[static_cast<size_t>(p)];
  PatchBoundary out;
  const bool knots = plan.patch_uses_knots[static_cast<size_t>(p)] != 0;
  for (int m = 0; m < 2; ++m) {
    const bool is_b = m == 1;
    const SurfaceMesh& mesh = is_b ? d.mesh_b : d.mesh_a;
    const std::vector<int>& face_patch = is_b ? d.face_patch_b : d.face_patch_a;
    const char name = is_b ? 'b' : 'a';
    std::vector<BoundaryEntry>& loop = is_b ? out.b : out.a;
    int side_id = 0;
    Vertex last_end;
    for (const PatchSide& ps : patch.sides) {
      if (ps.chain < 0 || ps.chain >= static_cast<int>(d.chains.size()))
        throw Error(ErrorCode::kInvalidArgument, where(p, name) + " names chain " + std::to_string(ps.chain));
      const Chain& ch = d.chains[static_cast<size_t>(ps.chain)];
      const ChainParam& cp = plan.chains[static_cast<size_t>(ps.chain)];
      const std::vector<Vertex>& path = is_b ? ch.path_b : ch.path_a;
      const std::vector<int>& kidx = is_b ? cp.knot_index_b : cp.knot_index_a;
      const std::vector<double>& tt = is_b ? cp.t_b : cp.t_a;
      std::vector<size_t> used;  // knots used as corners
      for (size_t k = 0; k < cp.knots.size(); ++k)
        if (knots || k == 0 || k + 1 == cp.knots.size()) used.push_back(k);
      const Vertex start = ps.reversed ? path.back() : path.front();
      if (last_end.is_valid() && start != last_end)
        throw Error(ErrorCode::kMappingFailed, where(p, name) + ": chain " + std::to_string(ps.chain) +
                                                   " does not start where the previous side ends");
      last_end = ps.reversed ? path.front() : path.back();
      const size_t nu = used.size();
      for (size_t q = 0; q + 1 < nu; ++q) {
        // Polygon side from knot ka to knot kb (in patch order).
        const size_t ka = ps.reversed ? used[nu - 1 - q] : used[q];
        const size_t kb = ps.reversed ? used[nu - 2 - q] : used[q + 1];
        if (m == 0)
          out.sides.push_back(PolygonSide{ps.chain, ps.reversed, cp.knots[std::min(ka, kb)],
                                          cp.knots[std::max(ka, kb)]});
        const int ia = kidx[ka], ib = kidx[kb];
        const int step = ia < ib ? 1 : -1;
        for (int i = ia; i != ib; i += step)
          loop.push_back(BoundaryEntry{path[static_cast<size_t>(i)], side_id, tt[static_cast<size_t>(i)], i == ia});
        ++side_id;
      }
    }
    if (loop.empty() || last_end != loop.front().v)
      throw Error(ErrorCode::kMappingFailed, where(p, name) + ": its chains do not close into a cycle");
    if (out.sides.size() < 3)
      throw Error(ErrorCode::kMappingFailed, where(p, name) + " has " + std::to_string(out.sides.size()) +
                                                 " polygon sides (needs 3)");
    // Simple cycle with the patch on the left of every boundary halfedge.
    std::vector<Vertex> vs;
    for (const auto& e : loop) vs.push_back(e.v);
    std::sort(vs.begin(), vs.end());
    if (std::adjacent_find(vs.begin(), vs.end()) != vs.end())
      throw Error(ErrorCode::kMappingFailed, where(p, name) + ": its boundary passes vertex " +
                                                 std::to_string(std::adjacent_find(vs.begin(), vs.end())->idx()) +
                                                 " twice (not a simple cycle)");
    for (size_t i = 0; i < loop.size(); ++i) {
      const Vertex u = loop[i].v, v = loop[(i + 1) % loop.size()].v;
      const Halfedge h = mesh.find_halfedge(u, v);
      if (!h.is_valid())
        throw Error(ErrorCode::kMappingFailed, where(p, name) + ": boundary vertices " + std::to_string(u.idx()) +
                                                   " and " + std::to_string(v.idx()) + " are not adjacent");
      const Face f = mesh.face(h), g = mesh.face(SurfaceMesh::opposite(h));
      if (!f.is_valid() || face_patch[static_cast<size_t>(f.idx())] != p ||
          (g.is_valid() && face_patch[static_cast<size_t>(g.idx())] == p))
        throw Error(ErrorCode::kMappingFailed,
                    where(p, name) + ": the patch is not on the left of its boundary at edge " +
                        std::to_string(u.idx()) + "-" + std::to_string(v.idx()));
    }
  }
  return out;
}

}  // namespace param_detail

using param_detail::BoundaryEntry;
using param_detail::chain_parameters;
using param_detail::PatchBoundary;

namespace {

struct MeshSide {
  SurfaceMesh* mesh;
  std::vector<int>* face_patch;
  std::vector<Face> Patch::*faces;
  char name;
};

MeshSide side_of(Decomposition& d, bool b) {
  return b ? MeshSide{&d.mesh_b, &d.face_patch_b, &Patch::faces_b, 'b'}
           : MeshSide{&d.mesh_a, &d.face_patch_a, &Patch::faces_a, 'a'};
}

/// Splits edge e at parameter t of halfedge(e, 0); the new faces join the patch of the face
/// they were cut from.
Vertex split_edge_tracked(Decomposition& d, const MeshSide& s, Edge e, double t) {
  SurfaceMesh& mesh = *s.mesh;
  const Halfedge h = SurfaceMesh::halfedge(e, 0);
  const Vertex b = mesh.to_vertex(h);
  const Face fh = mesh.face(h), fo = mesh.face(SurfaceMesh::opposite(h));
  const int ph = fh.is_valid() ? (*s.face_patch)[static_cast<size_t>(fh.idx())] : -1;
  const int po = fo.is_valid() ? (*s.face_patch)[static_cast<size_t>(fo.idx())] : -1;
  const Vertex m = mesh.split_edge(e, t);
  s.face_patch->resize(mesh.n_faces(), -1);
  auto assign = [&](Halfedge g, int patch) {
    const Face f = mesh.face(g);
    if (!f.is_valid() || patch < 0) return;
    (*s.face_patch)[static_cast<size_t>(f.idx())] = patch;
    (d.patches[static_cast<size_t>(patch)].*s.faces).push_back(f);
  };
  assign(mesh.find_halfedge(m, b), ph);
  assign(mesh.find_halfedge(b, m), po);
  return m;
}

Vertex split_face_tracked(Decomposition& d, const MeshSide& s, Face f) {
  SurfaceMesh& mesh = *s.mesh;
  const int p = (*s.face_patch)[static_cast<size_t>(f.idx())];
  const size_t before = mesh.n_faces();
  const Vertex m = mesh.split_face(f, Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3));
  s.face_patch->resize(mesh.n_faces(), -1);
  for (size_t g = before; g < mesh.n_faces(); ++g) {
    (*s.face_patch)[g] = p;
    (d.patches[static_cast<size_t>(p)].*s.faces).push_back(Face(static_cast<int>(g)));
  }
  return m;
}

double path_length(const SurfaceMesh& mesh, const std::vector<Vertex>& path) {
  double l = 0;
  for (size_t i = 0; i + 1 < path.size(); ++i) l += (mesh.position(path[i + 1]) - mesh.position(path[i])).norm();
  return l;
}

void validate(const Decomposition& d) {
  auto bad = [](const std::string& m) { throw Error(ErrorCode::kInvalidArgument, "decomposition: " + m); };
  if (d.face_patch_a.size() != d.mesh_a.n_faces() || d.face_patch_b.size() != d.mesh_b.n_faces())
    bad("face_patch arrays do not match the face counts");
  const int np = static_cast<int>(d.patches.size());
  for (int m = 0; m < 2; ++m) {
    const SurfaceMesh& mesh = m ? d.mesh_b : d.mesh_a;
    const auto& fp = m ? d.face_patch_b : d.face_patch_a;
    const auto& feat = m ? d.feature_b : d.feature_a;
    const std::string mn = m ? "mesh b" : "mesh a";
    for (size_t f = 0; f < fp.size(); ++f)
      if (fp[f] < 0 || fp[f] >= np) bad("face " + std::to_string(f) + " of " + mn + " has no patch");
    for (int p = 0; p < np; ++p)
      for (Face f : m ? d.patches[static_cast<size_t>(p)].faces_b : d.patches[static_cast<size_t>(p)].faces_a)
        if (!f.is_valid() || static_cast<size_t>(f.idx()) >= fp.size() || fp[static_cast<size_t>(f.idx())] != p)
          bad("patch " + std::to_string(p) + " lists face " + std::to_string(f.idx()) + " of " + mn +
              " that face_patch does not give it");
    for (size_t c = 0; c < d.chains.size(); ++c) {
      const Chain& ch = d.chains[c];
      const auto& path = m ? ch.path_b : ch.path_a;
      const std::string cn = "chain " + std::to_string(c) + " on " + mn;
      if (path.size() < 2) bad(cn + " has fewer than 2 vertices");
      if (ch.from < 0 || ch.to < 0 || ch.from >= static_cast<int>(feat.size()) || ch.to >= static_cast<int>(feat.size()))
        bad(cn + " has invalid features");
      if (path.front() != feat[static_cast<size_t>(ch.from)] || path.back() != feat[static_cast<size_t>(ch.to)])
        bad(cn + " does not run between its features");
      for (size_t i = 0; i + 1 < path.size(); ++i) {
        if (!path[i].is_valid() || static_cast<size_t>(path[i].idx()) >= mesh.n_vertices() ||
            !path[i + 1].is_valid() || static_cast<size_t>(path[i + 1].idx()) >= mesh.n_vertices())
          bad(cn + " has an invalid vertex");
        if (!mesh.find_halfedge(path[i], path[i + 1]).is_valid())
          bad(cn + ": path vertices " + std::to_string(i) + " and " + std::to_string(i + 1) + " are not adjacent");
      }
    }
  }
  if (d.patches.empty()) bad("no patches");
}

/// Puts a knot (polygon corner) on chain c inside the knot gap [g0, g1] on both meshes.
/// The knot goes near g0 + target (g1 - g0), within halfwidth (g1 - g0) of it.
void insert_knot(Decomposition& d, MappingPlan& plan, int c, size_t gap, double target, double halfwidth) {
  MappingPlan& counts = plan;
  ChainParam& cp = plan.chains[static_cast<size_t>(c)];
  const double g0 = cp.knots[gap], g1 = cp.knots[gap + 1];
  const double gl = g1 - g0, lo_mid = g0 + (target - halfwidth) * gl, hi_mid = g0 + (target + halfwidth) * gl;
  // Chain vertices of both meshes in the gap; pick the parameter in the middle half of the gap
  // farthest from all of them (so no split lands next to a vertex); reuse a vertex that both
  // meshes have at exactly the same parameter (identical inputs).
  std::vector<double> ts{g0, g1};
  for (double t : cp.t_a)
    if (t > g0 && t < g1) ts.push_back(t);
  for (double t : cp.t_b)
    if (t > g0 && t < g1) ts.push_back(t);
  std::sort(ts.begin(), ts.end());
  double tau = g0 + target * gl, best = -1.0;
  for (size_t i = 0; i + 1 < ts.size(); ++i) {
    if (ts[i] == ts[i + 1] && ts[i] >= lo_mid && ts[i] <= hi_mid &&
        std::count(cp.t_a.begin(), cp.t_a.end(), ts[i]) && std::count(cp.t_b.begin(), cp.t_b.end(), ts[i])) {
      tau = ts[i];
      best = std::numeric_limits<double>::infinity();
      break;
    }
    if (ts[i + 1] < lo_mid || ts[i] > hi_mid) continue;
    const double cand = std::clamp(0.5 * (ts[i] + ts[i + 1]), lo_mid, hi_mid);
    const double score = std::min(cand - ts[i], ts[i + 1] - cand);
    if (score > best) {
      best = score;
      tau = cand;
    }
  }
  Chain& ch = d.chains[static_cast<size_t>(c)];
  for (int m = 0; m < 2; ++m) {
    const MeshSide s = side_of(d, m == 1);
    std::vector<Vertex>& path = m ? ch.path_b : ch.path_a;
    std::vector<double>& tt = m ? cp.t_b : cp.t_a;
    std::vector<int>& kidx = m ? cp.knot_index_b : cp.knot_index_a;
    int at = -1;
    for (size_t i = 0; i < tt.size(); ++i)
      if (tt[i] == tau) at = static_cast<int>(i);
    if (at < 0) {
      size_t i = 0;
      while (!(tt[i] < tau && tau < tt[i + 1])) ++i;
      const double frac = (tau - tt[i]) / (tt[i + 1] - tt[i]);
      const Halfedge h = s.mesh->find_halfedge(path[i], path[i + 1]);
      const Edge e = SurfaceMesh::edge(h);
      const bool forward = SurfaceMesh::halfedge(e, 0) == h;
      const Vertex v = split_edge_tracked(d, s, e, forward ? frac : 1.0 - frac);
      path.insert(path.begin() + static_cast<long>(i) + 1, v);
      tt.insert(tt.begin() + static_cast<long>(i) + 1, tau);
      for (int& k : kidx)
        if (k > static_cast<int>(i)) ++k;
      at = static_cast<int>(i) + 1;
      ++counts.split_chain_edges;
    }
    const auto pos = std::upper_bound(cp.knots.begin(), cp.knots.end(), tau) - cp.knots.begin();
    kidx.insert(kidx.begin() + pos, at);
  }
  cp.knots.insert(std::upper_bound(cp.knots.begin(), cp.knots.end(), tau), tau);
  cp.t_a = chain_parameters(d.mesh_a, ch.path_a, cp.knots, cp.knot_index_a, c, 'a');
  cp.t_b = chain_parameters(d.mesh_b, ch.path_b, cp.knots, cp.knot_index_b, c, 'b');
}

/// Splits the interior edges of patch p joining two vertices of one polygon side (corners
/// belong to both of their sides), then the triangles with all corners on one side.
void split_along_sides(Decomposition& d, MappingPlan& plan, const PatchBoundary& pb, int p, bool b,
                       std::vector<std::array<int, 2>> vside) {
  const MeshSide s = side_of(d, b);
  SurfaceMesh& mesh = *s.mesh;
  const auto& loop = b ? pb.b : pb.a;
  const int n = static_cast<int>(pb.sides.size());
  vside.resize(mesh.n_vertices(), {-1, -1});
  for (const BoundaryEntry& e : loop)
    vside[static_cast<size_t>(e.v.idx())] = {e.side, e.corner ? (e.side + n - 1) % n : -1};
  auto shares = [&](std::initializer_list<Vertex> vs) {
    for (int cand : vside[static_cast<size_t>(vs.begin()->idx())]) {
      if (cand < 0) continue;
      bool all = true;
      for (Vertex v : vs) {
        const auto& sv = vside[static_cast<size_t>(v.idx())];
        all = all && (sv[0] == cand || sv[1] == cand);
      }
      if (all) return true;
    }
    return false;
  };
  std::vector<Edge> edges;
  const std::vector<Face>& faces = d.patches[static_cast<size_t>(p)].*s.faces;
  for (Face f : faces)
    for (Halfedge h : mesh.halfedges(f)) {
      const Halfedge o = SurfaceMesh::opposite(h);
      const Face g = mesh.face(o);
      if (!g.is_valid() || (*s.face_patch)[static_cast<size_t>(g.idx())] != p || o < h) continue;
      if (shares({mesh.from_vertex(h), mesh.to_vertex(h)})) edges.push_back(SurfaceMesh::edge(h));
    }
  for (Edge e : edges) {
    split_edge_tracked(d, s, e, 0.5);
    ++plan.split_interior_edges;
  }
  vside.resize(mesh.n_vertices(), {-1, -1});
  std::vector<Face> tris;
  for (Face f : d.patches[static_cast<size_t>(p)].*s.faces) {
    const auto vs = mesh.vertices(f);
    if (shares({vs[0], vs[1], vs[2]})) tris.push_back(f);
  }
  for (Face f : tris) {
    split_face_tracked(d, s, f);
    ++plan.split_faces;
  }
}

}  // namespace

MappingPlan prepare_for_mapping(Decomposition& d) {
  validate(d);
  MappingPlan plan;
  plan.chains.resize(d.chains.size());
  for (size_t c = 0; c < d.chains.size(); ++c) {
    ChainParam& cp = plan.chains[c];
    const Chain& ch = d.chains[c];
    cp.knots = {0.0, 1.0};
    cp.knot_index_a = {0, static_cast<int>(ch.path_a.size()) - 1};
    cp.knot_index_b = {0, static_cast<int>(ch.path_b.size()) - 1};
    cp.t_a = chain_parameters(d.mesh_a, ch.path_a, cp.knots, cp.knot_index_a, static_cast<int>(c), 'a');
    cp.t_b = chain_parameters(d.mesh_b, ch.path_b, cp.knots, cp.knot_index_b, static_cast<int>(c), 'b');
  }
  // Extra corners for patches with fewer than 3 chains.
  plan.patch_uses_knots.assign(d.patches.size(), 0);
  for (size_t p = 0; p < d.patches.size(); ++p) {
    const Patch& patch = d.patches[p];
    if (patch.sides.size() >= 3) continue;
    if (patch.sides.empty())
      throw Error(ErrorCode::kMappingFailed, "patch " + std::to_string(p) + " has no boundary chains");
    plan.patch_uses_knots[p] = 1;
    auto corners = [&] {
      size_t n = 0;
      for (const PatchSide& s : patch.sides) n += plan.chains[static_cast<size_t>(s.chain)].knots.size() - 1;
      return n;
    };
    double total_a = 0, total_b = 0;
    for (const PatchSide& s : patch.sides) {
      total_a += path_length(d.mesh_a, d.chains[static_cast<size_t>(s.chain)].path_a);
      total_b += path_length(d.mesh_b, d.chains[static_cast<size_t>(s.chain)].path_b);
    }
    while (corners() < 3) {
      const int c0 = patch.sides[0].chain;
      if (patch.sides.size() == 1 && plan.chains[static_cast<size_t>(c0)].knots.size() == 2) {
        // A loop: the first extra corner near a third of its length, the next one near the
        // middle of what remains (about two thirds).
        insert_knot(d, plan, c0, 0, 1.0 / 3.0, 1.0 / 6.0);
        continue;
      }
      int best_c = -1;
      size_t best_gap = 0;
      double best = -1;
      for (const PatchSide& s : patch.sides) {
        const Chain& ch = d.chains[static_cast<size_t>(s.chain)];
        const double w = path_length(d.mesh_a, ch.path_a) / total_a + path_length(d.mesh_b, ch.path_b) / total_b;
        const auto& kn = plan.chains[static_cast<size_t>(s.chain)].knots;
        for (size_t g = 0; g + 1 < kn.size(); ++g)
          if ((kn[g + 1] - kn[g]) * w > best) {
            best = (kn[g + 1] - kn[g]) * w;
            best_c = s.chain;
            best_gap = g;
          }
      }
      insert_knot(d, plan, best_c, best_gap, 0.5, 0.25);
    }
  }
  // Splits along the sides, patch by patch (splits stay inside the patch).
  for (size_t p = 0; p < d.patches.size(); ++p) {
    const PatchBoundary pb = param_detail::patch_boundary(d, plan, static_cast<int>(p));
    split_along_sides(d, plan, pb, static_cast<int>(p), false, {});
    split_along_sides(d, plan, pb, static_cast<int>(p), true, {});
  }
  return plan;
}

}  // namespace polymorph
