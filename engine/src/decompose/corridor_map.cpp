// Mean-value map of a chain's corridor onto the unit disk (see corridor_map.h).

#include "corridor_map.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

namespace polymorph::decompose_detail {

namespace {

double half_tan_at(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 u = a - p, v = b - p;
  const double ang = std::atan2(u.cross(v).norm(), u.dot(v));
  return std::tan(0.5 * ang);
}

}  // namespace

std::optional<std::vector<Vec3>> corridor_map(const MeshNet& net, const std::vector<Vertex>& old_path) {
  const SurfaceMesh& m = net.mesh();
  if (old_path.size() < 2) return std::nullopt;
  const Halfedge h0 = m.find_halfedge(old_path[0], old_path[1]);
  if (!h0.is_valid()) return std::nullopt;
  // Flood fill over faces across edges outside the net.
  std::vector<char> in(m.n_faces(), 0);
  std::vector<Face> faces, stack;
  for (Halfedge h : {h0, SurfaceMesh::opposite(h0)}) {
    const Face f = m.face(h);
    if (f.is_valid() && !in[static_cast<size_t>(f.idx())]) {
      in[static_cast<size_t>(f.idx())] = 1;
      stack.push_back(f);
    }
  }
  while (!stack.empty()) {
    const Face f = stack.back();
    stack.pop_back();
    faces.push_back(f);
    for (Halfedge h : m.halfedges(f)) {
      if (net.edge_chain(SurfaceMesh::edge(h)) >= 0) continue;
      const Face g = m.face(SurfaceMesh::opposite(h));
      if (!g.is_valid() || in[static_cast<size_t>(g.idx())]) continue;
      in[static_cast<size_t>(g.idx())] = 1;
      stack.push_back(g);
    }
  }
  // Local vertex ids, boundary halfedges (region on their left).
  std::vector<int> local(m.n_vertices(), -1);
  std::vector<Vertex> verts;
  std::vector<Halfedge> bnd;
  for (Face f : faces)
    for (Halfedge h : m.halfedges(f)) {
      const Vertex v = m.to_vertex(h);
      if (local[static_cast<size_t>(v.idx())] < 0) {
        local[static_cast<size_t>(v.idx())] = static_cast<int>(verts.size());
        verts.push_back(v);
      }
      const Face g = m.face(SurfaceMesh::opposite(h));
      if (!g.is_valid() || !in[static_cast<size_t>(g.idx())]) bnd.push_back(h);
    }
  const long nv = static_cast<long>(verts.size()), nf = static_cast<long>(faces.size()), nb = static_cast<long>(bnd.size());
  if (nb < 3 || nv - (3 * nf + nb) / 2 + nf != 1) return std::nullopt;
  // One simple boundary loop: every boundary vertex starts exactly one boundary halfedge.
  std::vector<int> out_of(static_cast<size_t>(nv), -1);
  for (size_t k = 0; k < bnd.size(); ++k) {
    int& o = out_of[static_cast<size_t>(local[static_cast<size_t>(m.from_vertex(bnd[k]).idx())])];
    if (o >= 0) return std::nullopt;
    o = static_cast<int>(k);
  }
  std::vector<int> loop;
  std::vector<double> arc;
  double total = 0;
  int k = 0;
  do {
    const Halfedge h = bnd[static_cast<size_t>(k)];
    loop.push_back(local[static_cast<size_t>(m.from_vertex(h).idx())]);
    arc.push_back(total);
    total += (m.position(m.to_vertex(h)) - m.position(m.from_vertex(h))).norm();
    k = out_of[static_cast<size_t>(local[static_cast<size_t>(m.to_vertex(h).idx())])];
    if (k < 0 || loop.size() > bnd.size()) return std::nullopt;
  } while (k != 0);
  if (static_cast<long>(loop.size()) != nb || !(total > 0)) return std::nullopt;

  std::vector<Vec2> uv(static_cast<size_t>(nv), Vec2::Zero());
  std::vector<int> unknown(static_cast<size_t>(nv), 0);
  for (size_t i = 0; i < loop.size(); ++i) {
    const double a = 2.0 * std::numbers::pi * arc[i] / total;
    uv[static_cast<size_t>(loop[i])] = Vec2(std::cos(a), std::sin(a));
    unknown[static_cast<size_t>(loop[i])] = -1;
  }
  int n = 0;  // interior vertices get unknowns 0..n-1
  for (int& u : unknown)
    if (u == 0) u = n++;
  if (n > 0) {
    // Symmetrized mean-value weights (positive), one entry per directed half of each edge.
    std::vector<Eigen::Triplet<double>> trip;
    Eigen::Matrix<double, Eigen::Dynamic, 2> rhs = Eigen::Matrix<double, Eigen::Dynamic, 2>::Zero(n, 2);
    std::vector<double> diag(static_cast<size_t>(n), 0.0);
    for (Face f : faces) {
      const auto vs = m.vertices(f);
      for (int c = 0; c < 3; ++c) {
        const Vertex u = vs[static_cast<size_t>(c)], v = vs[static_cast<size_t>((c + 1) % 3)], w = vs[static_cast<size_t>((c + 2) % 3)];
        const Vec3 &pu = m.position(u), &pv = m.position(v), &pw = m.position(w);
        const double len = std::max((pv - pu).norm(), 1e-300);
        // This face's share of edge (u, v): tan(half angle at u) / |uv| + same at v, halved.
        double wt = 0.5 * (half_tan_at(pu, pv, pw) + half_tan_at(pv, pw, pu)) / len;
        if (!std::isfinite(wt) || wt < 1e-12) wt = 1e-12;
        const int iu = unknown[static_cast<size_t>(local[static_cast<size_t>(u.idx())])];
        const int iv = unknown[static_cast<size_t>(local[static_cast<size_t>(v.idx())])];
        const Vec2& xu = uv[static_cast<size_t>(local[static_cast<size_t>(u.idx())])];
        const Vec2& xv = uv[static_cast<size_t>(local[static_cast<size_t>(v.idx())])];
        if (iu >= 0) {
          diag[static_cast<size_t>(iu)] += wt;
          if (iv >= 0) trip.emplace_back(iu, iv, -wt);
          else rhs.row(iu) += wt * xv.transpose();
        }
        if (iv >= 0) {
          diag[static_cast<size_t>(iv)] += wt;
          if (iu >= 0) trip.emplace_back(iv, iu, -wt);
          else rhs.row(iv) += wt * xu.transpose();
        }
      }
    }
    for (int i = 0; i < n; ++i) trip.emplace_back(i, i, diag[static_cast<size_t>(i)]);
    Eigen::SparseMatrix<double> A(n, n);
    A.setFromTriplets(trip.begin(), trip.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
    if (ldlt.info() != Eigen::Success) return std::nullopt;
    const Eigen::Matrix<double, Eigen::Dynamic, 2> x = ldlt.solve(rhs);
    if (!x.allFinite()) return std::nullopt;
    for (long i = 0; i < nv; ++i) {
      const int u = unknown[static_cast<size_t>(i)];
      if (u >= 0) uv[static_cast<size_t>(i)] = Vec2(x(u, 0), x(u, 1));
    }
  }
  std::vector<Vec3> out(m.n_vertices(), Vec3(1e6, 1e6, 0.0));
  for (long i = 0; i < nv; ++i) out[static_cast<size_t>(verts[static_cast<size_t>(i)].idx())] = Vec3(uv[static_cast<size_t>(i)].x(), uv[static_cast<size_t>(i)].y(), 0.0);
  return out;
}

}  // namespace polymorph::decompose_detail
