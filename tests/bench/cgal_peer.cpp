// CGAL peers (see cgal_peer.h). The only TU that includes CGAL's arrangement and
// parameterization headers.

#include "cgal_peer.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

#include <CGAL/Arr_overlay_2.h>
#include <CGAL/Arr_segment_traits_2.h>
#include <CGAL/Arrangement_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <Eigen/SparseLU>
#include <CGAL/Surface_mesh_parameterization/Error_code.h>
#include <CGAL/Surface_mesh_parameterization/Mean_value_coordinates_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>

#include "polymorph/core/error.h"
#include "polymorph/param/map_patches.h"

namespace polymorph::bench {

// ---------------------------------------------------------------- our arrangement counts

ArrangementCounts overlay_arrangement_counts(const PlanarOverlay& o) {
  const auto incident = [](const std::vector<std::array<int, 2>>& edges) {
    int n = 0;
    for (const auto& e : edges) n = std::max({n, e[0] + 1, e[1] + 1});
    std::vector<std::vector<int>> inc(static_cast<size_t>(n));
    for (size_t i = 0; i < edges.size(); ++i)
      for (int v : edges[i]) inc[static_cast<size_t>(v)].push_back(static_cast<int>(i));
    return inc;
  };
  const auto inc_a = incident(o.edges_a), inc_b = incident(o.edges_b);
  // Input edges of A (of B) each overlay vertex lies on.
  const auto on_edges = [](int input_vertex, int input_edge, const std::vector<std::vector<int>>& inc) {
    if (input_vertex >= 0) return input_vertex < static_cast<int>(inc.size()) ? inc[static_cast<size_t>(input_vertex)] : std::vector<int>{};
    return input_edge >= 0 ? std::vector<int>{input_edge} : std::vector<int>{};
  };
  const size_t nv = o.vertices.size();
  std::vector<std::vector<int>> ea(nv), eb(nv);
  for (size_t v = 0; v < nv; ++v) {
    ea[v] = on_edges(o.vertices[v].a, o.vertices[v].a_edge, inc_a);
    eb[v] = on_edges(o.vertices[v].b, o.vertices[v].b_edge, inc_b);
    std::sort(ea[v].begin(), ea[v].end());
    std::sort(eb[v].begin(), eb[v].end());
  }
  const auto share = [](const std::vector<int>& x, const std::vector<int>& y) {
    size_t i = 0, j = 0;
    while (i < x.size() && j < y.size()) {
      if (x[i] == y[j]) return true;
      x[i] < y[j] ? ++i : ++j;
    }
    return false;
  };
  // Undirected triangle edges with the triangles beside them.
  struct HalfEdge {
    int lo, hi, tri;
  };
  std::vector<HalfEdge> hes;
  hes.reserve(o.triangles.size() * 3);
  for (size_t t = 0; t < o.triangles.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int u = o.triangles[t][static_cast<size_t>(k)], w = o.triangles[t][static_cast<size_t>((k + 1) % 3)];
      hes.push_back({std::min(u, w), std::max(u, w), static_cast<int>(t)});
    }
  std::sort(hes.begin(), hes.end(), [](const HalfEdge& x, const HalfEdge& y) { return std::tie(x.lo, x.hi) < std::tie(y.lo, y.hi); });
  std::vector<int> parent(o.triangles.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int x) {
    while (parent[static_cast<size_t>(x)] != x) x = parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    return x;
  };
  ArrangementCounts c;
  c.vertices = static_cast<long>(nv);
  for (size_t i = 0; i < hes.size();) {
    size_t j = i;
    while (j < hes.size() && hes[j].lo == hes[i].lo && hes[j].hi == hes[i].hi) ++j;
    const auto u = static_cast<size_t>(hes[i].lo), w = static_cast<size_t>(hes[i].hi);
    if (share(ea[u], ea[w]) || share(eb[u], eb[w])) {
      ++c.edges;
    } else {
      if (j - i != 2)
        throw Error(ErrorCode::kOverlayFailed, "patch " + std::to_string(o.patch) + ": triangle edge (" + std::to_string(u) + ", " +
                                                   std::to_string(w) + ") lies on no input edge but has " + std::to_string(j - i) + " triangles");
      parent[static_cast<size_t>(find(hes[i].tri))] = find(hes[i + 1].tri);
    }
    i = j;
  }
  for (size_t t = 0; t < parent.size(); ++t)
    if (find(static_cast<int>(t)) == static_cast<int>(t)) ++c.faces;
  ++c.faces;  // the unbounded face
  return c;
}

// ---------------------------------------------------------------- CGAL overlay

namespace {

using Epeck = CGAL::Exact_predicates_exact_constructions_kernel;
using ArrTraits = CGAL::Arr_segment_traits_2<Epeck>;
using Arrangement = CGAL::Arrangement_2<ArrTraits>;
using EPoint = Epeck::Point_2;

constexpr double kBorderParamTolerance = 1e-9;  // as overlay_patch (planar_overlay.cpp)

Vec2 snap(const Vec2& p, int bits) {
  if (bits <= 0) return p;
  return Vec2(std::ldexp(std::nearbyint(std::ldexp(p.x(), bits)), -bits), std::ldexp(std::nearbyint(std::ldexp(p.y(), bits)), -bits));
}

double side_param(const PolygonSide& ps, double t) {
  const double len = ps.t1 - ps.t0;
  return ps.reversed ? (ps.t1 - t) / len : (t - ps.t0) / len;
}

/// Boundary entry of one side: polygon side, side parameter, chain parameter, corner flag.
struct BorderEntry {
  int vertex, side;
  double s, t;
  bool corner;
};

std::vector<BorderEntry> border_entries(const PatchMap& map, const MappedPatchSide& side) {
  std::vector<BorderEntry> out;
  int prev = -1;
  for (size_t k = 0; k < side.boundary.size(); ++k) {
    const int sd = side.boundary_side[k];
    const bool corner = sd != prev;
    const double t = side.boundary_chain_t[k];
    out.push_back({side.boundary[k], sd, corner ? 0.0 : side_param(map.sides[static_cast<size_t>(sd)], t), t, corner});
    prev = sd;
  }
  return out;
}

std::vector<std::pair<int, int>> edges_of(const std::vector<std::array<int, 3>>& tris) {
  std::vector<std::pair<int, int>> e;
  e.reserve(tris.size() * 3);
  for (const auto& t : tris)
    for (int k = 0; k < 3; ++k) {
      const int u = t[static_cast<size_t>(k)], w = t[static_cast<size_t>((k + 1) % 3)];
      e.emplace_back(std::min(u, w), std::max(u, w));
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  return e;
}

}  // namespace

struct CgalOverlay::Impl {
  std::vector<ArrTraits::X_monotone_curve_2> seg_a, seg_b;
  Arrangement arr_a, arr_b, out;
  ArrangementCounts counts;
};

CgalOverlay::CgalOverlay(const PatchMap& map, int bits) : impl_(std::make_unique<Impl>()) {
  const size_t n_sides = map.corners.size();
  std::vector<EPoint> corner(n_sides);
  for (size_t k = 0; k < n_sides; ++k) {
    const Vec2 c = snap(map.corners[k], bits);
    corner[k] = EPoint(c.x(), c.y());
  }
  const auto on_side = [&](int sd, double s) {
    const EPoint& c0 = corner[static_cast<size_t>(sd)];
    const EPoint& c1 = corner[(static_cast<size_t>(sd) + 1) % n_sides];
    return c0 + (c1 - c0) * Epeck::FT(s);
  };
  const auto interior_points = [&](const MappedPatchSide& side) {
    std::vector<EPoint> p(side.uv.size());
    for (size_t v = 0; v < side.uv.size(); ++v) {
      const Vec2 q = snap(side.uv[v], bits);
      p[v] = EPoint(q.x(), q.y());
    }
    return p;
  };
  std::vector<EPoint> pa = interior_points(map.a), pb = interior_points(map.b);
  const std::vector<BorderEntry> ba = border_entries(map, map.a), bb = border_entries(map, map.b);
  for (const BorderEntry& e : ba) pa[static_cast<size_t>(e.vertex)] = e.corner ? corner[static_cast<size_t>(e.side)] : on_side(e.side, e.s);
  // B border: merged with A's by side and parameter like overlay_patch; identified points take
  // A's point.
  const double tol = bits > 0 ? kBorderParamTolerance : 0.0;
  size_t i = 0, j = 0;
  while (j < bb.size()) {
    const BorderEntry& b = bb[j];
    if (i < ba.size() && ba[i].side < b.side) {
      ++i;
      continue;
    }
    if (i < ba.size() && ba[i].side == b.side) {
      const BorderEntry& a = ba[i];
      if (a.corner || b.corner) {  // corners of one side come first on both
        pb[static_cast<size_t>(b.vertex)] = corner[static_cast<size_t>(b.side)];
        if (a.corner) ++i;
        ++j;
        continue;
      }
      if (std::abs(a.t - b.t) <= tol) {
        pb[static_cast<size_t>(b.vertex)] = pa[static_cast<size_t>(a.vertex)];
        ++i;
        ++j;
        continue;
      }
      if (a.s < b.s) {
        ++i;
        continue;
      }
    }
    pb[static_cast<size_t>(b.vertex)] = b.corner ? corner[static_cast<size_t>(b.side)] : on_side(b.side, b.s);
    ++j;
  }
  for (const auto& [u, w] : edges_of(map.a.triangles)) impl_->seg_a.emplace_back(pa[static_cast<size_t>(u)], pa[static_cast<size_t>(w)]);
  for (const auto& [u, w] : edges_of(map.b.triangles)) impl_->seg_b.emplace_back(pb[static_cast<size_t>(u)], pb[static_cast<size_t>(w)]);
}

CgalOverlay::~CgalOverlay() = default;
CgalOverlay::CgalOverlay(CgalOverlay&&) noexcept = default;
CgalOverlay& CgalOverlay::operator=(CgalOverlay&&) noexcept = default;

void CgalOverlay::build() {
  impl_->out.clear();
  impl_->arr_a.clear();
  impl_->arr_b.clear();
  CGAL::insert_non_intersecting_curves(impl_->arr_a, impl_->seg_a.begin(), impl_->seg_a.end());
  CGAL::insert_non_intersecting_curves(impl_->arr_b, impl_->seg_b.begin(), impl_->seg_b.end());
}

ArrangementCounts CgalOverlay::overlay() {
  impl_->out.clear();
  CGAL::overlay(impl_->arr_a, impl_->arr_b, impl_->out);
  impl_->counts = {static_cast<long>(impl_->out.number_of_vertices()), static_cast<long>(impl_->out.number_of_edges()),
                   static_cast<long>(impl_->out.number_of_faces())};
  return impl_->counts;
}

ArrangementCounts CgalOverlay::counts() const { return impl_->counts; }
size_t CgalOverlay::segments_a() const { return impl_->seg_a.size(); }
size_t CgalOverlay::segments_b() const { return impl_->seg_b.size(); }

// ---------------------------------------------------------------- CGAL mean-value map

namespace {

using Epick = CGAL::Exact_predicates_inexact_constructions_kernel;
using CMesh = CGAL::Surface_mesh<Epick::Point_3>;
using CVertex = boost::graph_traits<CMesh>::vertex_descriptor;
using CHalfedge = boost::graph_traits<CMesh>::halfedge_descriptor;
namespace SMP = CGAL::Surface_mesh_parameterization;

/// Border parameterizer: every border vertex goes where `uv` (per vertex index) has it. The
/// polygon is convex, so the mean-value map with this border is a bijection.
class GivenPolygonBorder {
 public:
  GivenPolygonBorder() = default;
  explicit GivenPolygonBorder(const std::vector<Epick::Point_2>* uv) : uv_(uv) {}

  template <typename UVMap, typename IndexMap, typename ParameterizedMap>
  SMP::Error_code parameterize(const CMesh& mesh, CHalfedge bhd, UVMap uvmap, IndexMap, ParameterizedMap vpmap) const {
    if (bhd == boost::graph_traits<CMesh>::null_halfedge()) return SMP::ERROR_BORDER_TOO_SHORT;
    for (CHalfedge h : CGAL::halfedges_around_face(bhd, mesh)) {
      const CVertex v = CGAL::source(h, mesh);
      put(uvmap, v, (*uv_)[static_cast<size_t>(v.idx())]);
      put(vpmap, v, true);
    }
    return SMP::OK;
  }
  bool is_border_convex() const { return true; }

 private:
  const std::vector<Epick::Point_2>* uv_ = nullptr;
};

}  // namespace

struct CgalMeanValueMap::Impl {
  CMesh mesh;
  std::vector<Epick::Point_2> border_uv;
  CHalfedge border;
  CMesh::Property_map<CVertex, Epick::Point_2> uv;
};

CgalMeanValueMap::CgalMeanValueMap(const SurfaceMesh& mesh, const MappedPatchSide& side) : impl_(std::make_unique<Impl>()) {
  CMesh& m = impl_->mesh;
  for (const Vertex v : side.vertices) {
    const Vec3& p = mesh.position(v);
    m.add_vertex(Epick::Point_3(p.x(), p.y(), p.z()));
  }
  for (size_t t = 0; t < side.triangles.size(); ++t) {
    const auto& tr = side.triangles[t];
    if (m.add_face(CVertex(static_cast<CMesh::size_type>(tr[0])), CVertex(static_cast<CMesh::size_type>(tr[1])),
                   CVertex(static_cast<CMesh::size_type>(tr[2]))) == CMesh::null_face())
      throw Error(ErrorCode::kMappingFailed, "CGAL Surface_mesh refuses triangle " + std::to_string(t) + " of the patch side");
  }
  impl_->border_uv.resize(side.uv.size());
  for (size_t v = 0; v < side.uv.size(); ++v) impl_->border_uv[v] = Epick::Point_2(side.uv[v].x(), side.uv[v].y());
  // The border halfedge leaving boundary vertex 0 towards boundary vertex 1 (the border face is
  // on its other side in CGAL's convention: border halfedges have no face).
  impl_->border = CMesh::null_halfedge();
  for (CHalfedge h : m.halfedges())
    if (m.is_border(h)) {
      impl_->border = h;
      break;
    }
  if (impl_->border == CMesh::null_halfedge()) throw Error(ErrorCode::kMappingFailed, "patch side has no border");
  impl_->uv = m.add_property_map<CVertex, Epick::Point_2>("v:uv").first;
}

CgalMeanValueMap::~CgalMeanValueMap() = default;
CgalMeanValueMap::CgalMeanValueMap(CgalMeanValueMap&&) noexcept = default;
CgalMeanValueMap& CgalMeanValueMap::operator=(CgalMeanValueMap&&) noexcept = default;

void CgalMeanValueMap::parameterize(Solver solver) {
  SMP::Error_code err = SMP::OK;
  if (solver == Solver::kSparseLu) {
    using Lu = CGAL::Eigen_solver_traits<Eigen::SparseLU<CGAL::Eigen_sparse_matrix<double>::EigenType, Eigen::COLAMDOrdering<int>>>;
    using Param = SMP::Mean_value_coordinates_parameterizer_3<CMesh, GivenPolygonBorder, Lu>;
    err = SMP::parameterize(impl_->mesh, Param{GivenPolygonBorder(&impl_->border_uv)}, impl_->border, impl_->uv);
  } else {
    using Param = SMP::Mean_value_coordinates_parameterizer_3<CMesh, GivenPolygonBorder>;
    err = SMP::parameterize(impl_->mesh, Param{GivenPolygonBorder(&impl_->border_uv)}, impl_->border, impl_->uv);
  }
  if (err != SMP::OK) throw Error(ErrorCode::kMappingFailed, std::string("CGAL parameterize: ") + SMP::get_error_message(err));
}

std::vector<Vec2> CgalMeanValueMap::uv() const {
  std::vector<Vec2> out(impl_->mesh.number_of_vertices());
  for (CVertex v : impl_->mesh.vertices()) {
    const Epick::Point_2& q = impl_->uv[v];
    out[static_cast<size_t>(v.idx())] = Vec2(q.x(), q.y());
  }
  return out;
}

int count_flips(const std::vector<Vec2>& uv, const std::vector<std::array<int, 3>>& triangles) {
  int flips = 0;
  for (const auto& t : triangles)
    if (orientation_2d(uv[static_cast<size_t>(t[0])], uv[static_cast<size_t>(t[1])], uv[static_cast<size_t>(t[2])]) <= 0) ++flips;
  return flips;
}

}  // namespace polymorph::bench
