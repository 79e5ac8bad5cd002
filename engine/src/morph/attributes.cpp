#include "polymorph/morph/attributes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "polymorph/core/error.h"

namespace polymorph::morph {

Vec3 MorphAttributes::normal(size_t i, double t) const {
  const Vec3 n = (1.0 - t) * normal_a[i] + t * normal_b[i];
  const double l = n.norm();
  return l > 1e-300 ? Vec3(n / l) : normal_a[i];
}
Vec4 MorphAttributes::color(size_t i, double t) const { return (1.0 - t) * color_a[i] + t * color_b[i]; }
Vec2 MorphAttributes::uv(size_t i, double t) const { return (1.0 - t) * uv_a[i] + t * uv_b[i]; }

std::vector<Vec3> vertex_normals(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces) {
  std::vector<Vec3> n(positions.size(), Vec3::Zero());
  for (const auto& f : faces) {
    const Vec3& a = positions[static_cast<size_t>(f[0])];
    const Vec3& b = positions[static_cast<size_t>(f[1])];
    const Vec3& c = positions[static_cast<size_t>(f[2])];
    const Vec3 w = (b - a).cross(c - a);  // length = 2 * area: area weighting
    for (int v : f) n[static_cast<size_t>(v)] += w;
  }
  for (auto& x : n) {
    const double l = x.norm();
    x = l > 1e-300 ? Vec3(x / l) : Vec3(0, 0, 1);
  }
  return n;
}

namespace {

// Barycentric coordinates of p w.r.t. triangle (a, b, c), p projected onto its plane.
Vec3 barycentric(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e0 = b - a, e1 = c - a, d = p - a;
  const double d00 = e0.dot(e0), d01 = e0.dot(e1), d11 = e1.dot(e1), d20 = d.dot(e0), d21 = d.dot(e1);
  const double den = d00 * d11 - d01 * d01;
  if (!(std::abs(den) > 0)) return Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3);
  const double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den;
  return Vec3(1.0 - v - w, v, w);
}

struct Side {
  const SurfaceMesh& mesh;
  const std::vector<Vec3>& pos;              // merged positions on this side
  const std::vector<SurfacePoint>& on;       // merged vertex -> point on this side
  const std::vector<Face>& face_of;          // merged face -> input face (may be empty)
  std::vector<Vec3> vertex_normals;          // when the mesh has no corner normals
  std::vector<Face> faces;                   // merged face -> input face (resolved)
};

void check_face(const SurfaceMesh& mesh, Face f, const std::string& what) {
  if (!f.is_valid() || static_cast<size_t>(f.idx()) >= mesh.n_faces())
    throw Error(ErrorCode::kInvalidArgument, what + " refers to face " + std::to_string(f.idx()) + " of a mesh with " +
                                                 std::to_string(mesh.n_faces()) + " faces");
}

// The input face that contains merged face f: given, or the candidate around its corners' points
// whose barycentric coordinates of the merged centroid are the least negative.
Face containing_face(const Side& s, const MergedMesh& m, size_t f) {
  if (!s.face_of.empty()) return s.face_of[f];
  const auto& t = m.faces[f];
  const Vec3 c = (s.pos[static_cast<size_t>(t[0])] + s.pos[static_cast<size_t>(t[1])] + s.pos[static_cast<size_t>(t[2])]) / 3.0;
  Face best;
  double best_score = -std::numeric_limits<double>::infinity();
  auto consider = [&](Face cand) {
    const auto vs = s.mesh.vertices(cand);
    const Vec3 b = barycentric(c, s.mesh.position(vs[0]), s.mesh.position(vs[1]), s.mesh.position(vs[2]));
    const Vec3 q = b[0] * s.mesh.position(vs[0]) + b[1] * s.mesh.position(vs[1]) + b[2] * s.mesh.position(vs[2]);
    const double score = b.minCoeff() - (q - c).norm();
    if (score > best_score) {
      best_score = score;
      best = cand;
    }
  };
  for (int v : t) {
    const Face f0 = s.on[static_cast<size_t>(v)].face;
    check_face(s.mesh, f0, "merged vertex " + std::to_string(v));
    consider(f0);
    for (Vertex u : s.mesh.vertices(f0))
      for (Halfedge h : s.mesh.outgoing(u))
        if (s.mesh.face(h).is_valid()) consider(s.mesh.face(h));
  }
  return best;
}

struct CornerValues {
  Vec3 normal = Vec3::Zero();
  Vec2 uv = Vec2::Zero();
  Vec4 color = Vec4::Ones();
};

CornerValues corner_values(const Side& s, const MergedMesh& m, size_t f, int v, const AttributeOptions& opt) {
  const Face F = s.faces[f];
  const auto vs = s.mesh.vertices(F);
  const auto hs = s.mesh.halfedges(F);  // hs[i] owns the corner at vs[i]
  const SurfacePoint& sp = s.on[static_cast<size_t>(v)];
  Vec3 b;
  if (sp.face == F) {
    b = sp.bary;
  } else {
    b = barycentric(s.pos[static_cast<size_t>(v)], s.mesh.position(vs[0]), s.mesh.position(vs[1]), s.mesh.position(vs[2]));
    b = b.cwiseMax(0.0);
    const double sum = b.sum();
    b = sum > 0 ? Vec3(b / sum) : Vec3(1.0 / 3, 1.0 / 3, 1.0 / 3);
  }
  (void)m;
  CornerValues out;
  for (size_t i = 0; i < 3; ++i) {
    const auto h = static_cast<size_t>(hs[i].idx());
    if (opt.normals)
      out.normal += b[static_cast<Eigen::Index>(i)] *
                    (s.mesh.has_corner_normals() ? s.mesh.corner_normals()[h] : s.vertex_normals[static_cast<size_t>(vs[i].idx())]);
    if (s.mesh.has_corner_uvs()) out.uv += b[static_cast<Eigen::Index>(i)] * s.mesh.corner_uvs()[h];
  }
  if (s.mesh.has_corner_colors()) {
    out.color = Vec4::Zero();
    for (size_t i = 0; i < 3; ++i) out.color += b[static_cast<Eigen::Index>(i)] * s.mesh.corner_colors()[static_cast<size_t>(hs[i].idx())];
  }
  const double l = out.normal.norm();
  if (l > 1e-300) out.normal /= l;
  return out;
}

}  // namespace

MorphAttributes carry_attributes(const MergedMesh& m, const SurfaceMesh& mesh_a, const SurfaceMesh& mesh_b,
                                 const AttributeOptions& opt) {
  const size_t n = m.n_vertices();
  if (m.on_a.size() != n || m.on_b.size() != n || m.pos_b.size() != n)
    throw Error(ErrorCode::kInvalidArgument, "carry_attributes: the merged mesh has no on_a / on_b for its " +
                                                 std::to_string(n) + " vertices");
  if ((!m.face_a.empty() && m.face_a.size() != m.faces.size()) || (!m.face_b.empty() && m.face_b.size() != m.faces.size()))
    throw Error(ErrorCode::kInvalidArgument, "carry_attributes: face_a / face_b do not match the merged faces");
  Side sa{mesh_a, m.pos_a, m.on_a, m.face_a, {}, {}}, sb{mesh_b, m.pos_b, m.on_b, m.face_b, {}, {}};
  for (Side* s : {&sa, &sb}) {
    if (opt.normals && !s->mesh.has_corner_normals()) {
      std::vector<std::array<int, 3>> tris;
      tris.reserve(s->mesh.n_faces());
      for (size_t f = 0; f < s->mesh.n_faces(); ++f) {
        const auto vs = s->mesh.vertices(Face(static_cast<int>(f)));
        tris.push_back({vs[0].idx(), vs[1].idx(), vs[2].idx()});
      }
      s->vertex_normals = vertex_normals(s->mesh.positions(), tris);
    }
    s->faces.resize(m.faces.size());
    for (size_t f = 0; f < m.faces.size(); ++f) {
      s->faces[f] = containing_face(*s, m, f);
      check_face(s->mesh, s->faces[f], "merged face " + std::to_string(f));
    }
  }
  const bool colors = opt.colors && (mesh_a.has_corner_colors() || mesh_b.has_corner_colors());
  const bool uvs = opt.uvs && mesh_a.has_corner_uvs() && mesh_b.has_corner_uvs();

  MorphAttributes out;
  out.same_texture = opt.texture_a == opt.texture_b;
  out.faces.resize(m.faces.size());
  // Per merged vertex, the output vertices made so far (values compared within tolerance).
  std::vector<std::vector<int>> made(n);
  auto same = [&](int o, const CornerValues& a, const CornerValues& b) {
    const auto k = static_cast<size_t>(o);
    const double tol = opt.merge_tolerance;
    if (opt.normals && ((out.normal_a[k] - a.normal).norm() > tol || (out.normal_b[k] - b.normal).norm() > tol)) return false;
    if (uvs && ((out.uv_a[k] - a.uv).norm() > tol || (out.uv_b[k] - b.uv).norm() > tol)) return false;
    if (colors && ((out.color_a[k] - a.color).norm() > tol || (out.color_b[k] - b.color).norm() > tol)) return false;
    return true;
  };
  for (size_t f = 0; f < m.faces.size(); ++f)
    for (size_t k = 0; k < 3; ++k) {
      const int v = m.faces[f][k];
      const CornerValues a = corner_values(sa, m, f, v, opt), b = corner_values(sb, m, f, v, opt);
      int found = -1;
      for (int o : made[static_cast<size_t>(v)])
        if (same(o, a, b)) {
          found = o;
          break;
        }
      if (found < 0) {
        found = static_cast<int>(out.vertex.size());
        out.vertex.push_back(v);
        if (opt.normals) {
          out.normal_a.push_back(a.normal);
          out.normal_b.push_back(b.normal);
        }
        if (uvs) {
          out.uv_a.push_back(a.uv);
          out.uv_b.push_back(b.uv);
        }
        if (colors) {
          out.color_a.push_back(a.color);
          out.color_b.push_back(b.color);
        }
        made[static_cast<size_t>(v)].push_back(found);
      }
      out.faces[f][k] = found;
    }
  return out;
}

}  // namespace polymorph::morph
