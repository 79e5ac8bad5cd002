#include "polymorph/mesh/surface_mesh.h"

#include <algorithm>
#include <cstdint>

#include <nlohmann/json.hpp>

namespace polymorph {

namespace {

// The faces before the first one with a vertex out of range or repeated are built; that face
// throws when its turn comes (after the errors of the faces before it).
size_t buildable_prefix(const std::vector<std::array<int, 3>>& triangles, int nv) {
  size_t n_ok = 0;
  while (n_ok < triangles.size()) {
    const auto& t = triangles[n_ok];
    if (t[0] < 0 || t[0] >= nv || t[1] < 0 || t[1] >= nv || t[2] < 0 || t[2] >= nv) break;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) break;
    ++n_ok;
  }
  return n_ok;
}

// Directed edge uses (corner k of face f: t[k] -> t[k+1], slot 3f+k), grouped by their from
// vertex and sorted by (to, slot): the earliest use of u -> w is the first entry for w.
struct DirectedUses {
  std::vector<std::uint32_t> off;
  std::vector<std::uint64_t> uses;  // to << 32 | slot
  // Slot of the earliest use of a -> b, or -1.
  long first_use(int a, int b) const {
    const std::uint64_t* lo = uses.data() + off[static_cast<size_t>(a)];
    const std::uint64_t* hi = uses.data() + off[static_cast<size_t>(a) + 1];
    const std::uint64_t* it = std::lower_bound(lo, hi, static_cast<std::uint64_t>(static_cast<std::uint32_t>(b)) << 32);
    return it != hi && static_cast<int>(*it >> 32) == b ? static_cast<long>(static_cast<std::uint32_t>(*it)) : -1;
  }
};

DirectedUses directed_uses(const std::vector<std::array<int, 3>>& triangles, size_t n_ok, int nv) {
  DirectedUses d;
  d.off.assign(static_cast<size_t>(nv) + 1, 0);
  for (size_t f = 0; f < n_ok; ++f)
    for (int v : triangles[f]) ++d.off[static_cast<size_t>(v) + 1];
  for (size_t v = 0; v < static_cast<size_t>(nv); ++v) d.off[v + 1] += d.off[v];
  d.uses.resize(3 * n_ok);
  {
    std::vector<std::uint32_t> fill(d.off.begin(), d.off.end() - 1);
    for (size_t f = 0; f < n_ok; ++f)
      for (size_t k = 0; k < 3; ++k)
        d.uses[fill[static_cast<size_t>(triangles[f][k])]++] =
            static_cast<std::uint64_t>(triangles[f][(k + 1) % 3]) << 32 | static_cast<std::uint32_t>(3 * f + k);
  }
  for (size_t v = 0; v < static_cast<size_t>(nv); ++v)
    if (d.off[v + 1] - d.off[v] > 1) std::sort(d.uses.begin() + d.off[v], d.uses.begin() + d.off[v + 1]);
  return d;
}

void check_face_vertices(const std::array<int, 3>& t, size_t fi, int nv) {
  for (int k = 0; k < 3; ++k) {
    if (t[k] < 0 || t[k] >= nv)
      throw Error(ErrorCode::kIndexOutOfRange,
                  "face " + std::to_string(fi) + " refers to vertex " + std::to_string(t[k]) +
                      " but the mesh has " + std::to_string(nv) + " vertices",
                  {{"face", fi}, {"vertex", t[k]}});
  }
  if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
    throw Error(ErrorCode::kDegenerateFace,
                "face " + std::to_string(fi) + " repeats a vertex (" + std::to_string(t[0]) +
                    ", " + std::to_string(t[1]) + ", " + std::to_string(t[2]) + ")",
                {{"face", fi}});
}

// a -> b was used by an earlier corner: a third face on the edge, or a flipped neighbour.
[[noreturn]] void throw_edge_reused(size_t fi, int a, int b, bool shared_reverse) {
  throw Error(shared_reverse ? ErrorCode::kNonManifoldEdge
                             : ErrorCode::kInconsistentOrientation,
              "face " + std::to_string(fi) + ": edge (" + std::to_string(a) + ", " +
                  std::to_string(b) + ") " +
                  (shared_reverse ? "is shared by more than two faces"
                                  : "has the same direction in two faces (flipped neighbour)"),
              {{"face", fi}, {"edge", {a, b}}});
}

}  // namespace

SurfaceMesh SurfaceMesh::from_triangles(const std::vector<Vec3>& positions,
                                        const std::vector<std::array<int, 3>>& triangles) {
  SurfaceMesh m;
  const int nv = static_cast<int>(positions.size());
  const size_t nf = triangles.size();
  m.pos_.reserve(positions.size());
  m.v_out_.reserve(positions.size());
  for (const auto& p : positions) m.add_vertex(p);
  m.he_to_.reserve(3 * nf);
  for (auto* v : {&m.he_next_, &m.he_prev_}) v->reserve(3 * nf);
  m.he_face_.reserve(3 * nf);
  m.f_he_.reserve(nf);
  const size_t n_ok = buildable_prefix(triangles, nv);
  const DirectedUses du = directed_uses(triangles, n_ok, nv);
  std::vector<Halfedge> he_of_slot(3 * n_ok);
  for (size_t fi = 0; fi < nf; ++fi) {
    const auto& t = triangles[fi];
    check_face_vertices(t, fi, nv);
    std::array<Halfedge, 3> hs;
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      const long slot = static_cast<long>(3 * fi) + k;
      const long same = du.first_use(a, b), rev = du.first_use(b, a);
      if (same >= 0 && same < slot) throw_edge_reused(fi, a, b, rev >= 0 && rev < slot);
      if (rev >= 0 && rev < slot) {
        hs[k] = opposite(he_of_slot[static_cast<size_t>(rev)]);
        if (!m.is_boundary(hs[k]))
          throw Error(ErrorCode::kNonManifoldEdge,
                      "face " + std::to_string(fi) + ": edge (" + std::to_string(a) + ", " +
                          std::to_string(b) + ") is shared by more than two faces",
                      {{"face", fi}, {"edge", {a, b}}});
      } else {
        hs[k] = m.new_edge(Vertex(a), Vertex(b));
      }
      he_of_slot[static_cast<size_t>(slot)] = hs[k];
    }
    Face f = m.new_face();
    m.link_face(f, hs[0], hs[1], hs[2]);
  }
  m.link_boundary();
  m.check_vertex_fans();
  return m;
}

// Link boundary halfedges and choose outgoing halfedges (boundary ones first).
void SurfaceMesh::link_boundary() {
  const int nv = static_cast<int>(n_vertices());
  const size_t nh = n_halfedges();
  std::vector<int> boundary_out_count(static_cast<size_t>(nv), 0);
  for (size_t i = 0; i < nh; ++i) {
    Halfedge h(static_cast<int>(i));
    Vertex from = from_vertex(h);
    if (!v_out_[idx(from)].is_valid()) v_out_[idx(from)] = h;
    if (is_boundary(h)) {
      v_out_[idx(from)] = h;
      ++boundary_out_count[idx(from)];
    }
  }
  for (int v = 0; v < nv; ++v)
    if (boundary_out_count[static_cast<size_t>(v)] > 1)
      throw Error(ErrorCode::kNonManifoldVertex,
                  "vertex " + std::to_string(v) + " joins " +
                      std::to_string(boundary_out_count[static_cast<size_t>(v)]) +
                      " separate fans of faces (non-manifold vertex)",
                  {{"vertex", v}});
  for (size_t i = 0; i < nh; ++i) {
    Halfedge h(static_cast<int>(i));
    if (!is_boundary(h)) continue;
    Halfedge n = v_out_[idx(to_vertex(h))];  // the boundary halfedge leaving to_vertex
    he_next_[i] = n;
    he_prev_[idx(n)] = h;
  }
}

// A vertex whose faces form several closed fans (a pinch) is non-manifold too.
void SurfaceMesh::check_vertex_fans() const {
  const int nv = static_cast<int>(n_vertices());
  const size_t nh = n_halfedges();
  std::vector<char> seen(nh, 0);
  for (int v = 0; v < nv; ++v) {
    Halfedge start = v_out_[static_cast<size_t>(v)];
    if (!start.is_valid()) continue;
    size_t fan = 0;
    Halfedge h = start;
    do {
      seen[idx(h)] = 1;
      ++fan;
      h = next(opposite(h));
    } while (h != start && fan <= nh);
  }
  for (size_t i = 0; i < nh; ++i)
    if (!seen[i]) {
      Halfedge h(static_cast<int>(i));
      const int v = from_vertex(h).idx();
      throw Error(ErrorCode::kNonManifoldVertex,
                  "vertex " + std::to_string(v) +
                      " joins several separate fans of faces (non-manifold vertex)",
                  {{"vertex", v}});
    }
}

Vertex SurfaceMesh::add_vertex(const Vec3& p) {
  pos_.push_back(p);
  v_out_.push_back(Halfedge());
  vertex_props_.resize(pos_.size());
  return Vertex(static_cast<int>(pos_.size() - 1));
}

void SurfaceMesh::grow_halfedges() {
  const size_t n = he_to_.size();
  he_next_.resize(n);
  he_prev_.resize(n);
  he_face_.resize(n);
  if (normals_on_) corner_normal_.resize(n, Vec3::Zero());
  if (uvs_on_) corner_uv_.resize(n, Vec2::Zero());
  if (colors_on_) corner_color_.resize(n, Vec4::Ones());
  halfedge_props_.resize(n);
  edge_props_.resize(n / 2);
}

Halfedge SurfaceMesh::new_edge(Vertex a, Vertex b) {
  he_to_.push_back(b);
  he_to_.push_back(a);
  grow_halfedges();
  return Halfedge(static_cast<int>(he_to_.size() - 2));
}

Face SurfaceMesh::new_face() {
  f_he_.push_back(Halfedge());
  face_props_.resize(f_he_.size());
  return Face(static_cast<int>(f_he_.size() - 1));
}

void SurfaceMesh::link_face(Face f, Halfedge h0, Halfedge h1, Halfedge h2) {
  const std::array<Halfedge, 3> hs{h0, h1, h2};
  for (int k = 0; k < 3; ++k) {
    he_next_[idx(hs[k])] = hs[(k + 1) % 3];
    he_prev_[idx(hs[k])] = hs[(k + 2) % 3];
    he_face_[idx(hs[k])] = f;
  }
  f_he_[idx(f)] = h0;
}

Halfedge SurfaceMesh::find_halfedge(Vertex a, Vertex b) const {
  Halfedge start = halfedge(a);
  if (!start.is_valid()) return Halfedge();
  Halfedge h = start;
  // Walk clockwise from the boundary halfedge (or anywhere on a closed fan): visits all.
  size_t guard = 0;
  do {
    if (to_vertex(h) == b) return h;
    h = next(opposite(h));
  } while (h != start && ++guard <= n_halfedges());
  return Halfedge();
}

std::vector<Halfedge> SurfaceMesh::outgoing(Vertex v) const {
  std::vector<Halfedge> out;
  Halfedge start = halfedge(v);
  if (!start.is_valid()) return out;
  // halfedge(v) of a boundary vertex is the boundary one; rotating clockwise from it visits the
  // fan in clockwise order, so collect clockwise and reverse to get counter-clockwise order
  // starting at start.
  Halfedge h = start;
  size_t guard = 0;
  do {
    out.push_back(h);
    h = next(opposite(h));
  } while (h != start && ++guard <= n_halfedges());
  std::reverse(out.begin() + 1, out.end());
  return out;
}

std::vector<Vertex> SurfaceMesh::neighbors(Vertex v) const {
  std::vector<Vertex> out;
  for (Halfedge h : outgoing(v)) out.push_back(to_vertex(h));
  return out;
}

std::array<Vertex, 3> SurfaceMesh::vertices(Face f) const {
  Halfedge h = halfedge(f);
  return {to_vertex(h), to_vertex(next(h)), to_vertex(next(next(h)))};
}

std::array<Halfedge, 3> SurfaceMesh::halfedges(Face f) const {
  Halfedge h = halfedge(f);
  return {h, next(h), next(next(h))};
}

double SurfaceMesh::edge_length(Edge e) const {
  Halfedge h = halfedge(e, 0);
  return (position(to_vertex(h)) - position(from_vertex(h))).norm();
}

double SurfaceMesh::face_area(Face f) const {
  auto v = vertices(f);
  return 0.5 * (position(v[1]) - position(v[0])).cross(position(v[2]) - position(v[0])).norm();
}

Vec3 SurfaceMesh::face_normal(Face f) const {
  auto v = vertices(f);
  Vec3 n = (position(v[1]) - position(v[0])).cross(position(v[2]) - position(v[0]));
  const double len = n.norm();
  return len > 0 ? Vec3(n / len) : Vec3::Zero();
}

double SurfaceMesh::surface_area() const {
  double a = 0;
  for (size_t f = 0; f < n_faces(); ++f) a += face_area(Face(static_cast<int>(f)));
  return a;
}

Vertex SurfaceMesh::split_edge(Edge e, double t) {
  // Before: h = a->b, o = b->a; faces F = (a, b, c) on h's side, H = (b, a, d) on o's side.
  // After:  h = a->m, o = m->a, new edge mb = m->b / bm = b->m;
  //         F = (a, m, c), G = (m, b, c), H = (m, a, d), G' = (b, m, d).
  // A corner value lives on the halfedge that points to the corner's vertex in its face.
  const Halfedge h = halfedge(e, 0);
  const Halfedge o = opposite(h);
  const Vertex a = from_vertex(h), b = to_vertex(h);
  const bool h_inner = !is_boundary(h), o_inner = !is_boundary(o);
  const Halfedge hn = next(h), hp = prev(h), on = next(o), op = prev(o);
  const Vertex m = add_vertex((1.0 - t) * position(a) + t * position(b));

  auto lerp_into = [&](Halfedge into_a, Halfedge into_b, Halfedge dst) {
    if (normals_on_) {
      Vec3 n = (1.0 - t) * corner_normal_[idx(into_a)] + t * corner_normal_[idx(into_b)];
      if (n.norm() > 0) n.normalize();
      corner_normal_[idx(dst)] = n;
    }
    if (uvs_on_) corner_uv_[idx(dst)] = (1.0 - t) * corner_uv_[idx(into_a)] + t * corner_uv_[idx(into_b)];
    if (colors_on_)
      corner_color_[idx(dst)] = (1.0 - t) * corner_color_[idx(into_a)] + t * corner_color_[idx(into_b)];
  };
  auto copy_corner = [&](Halfedge src, Halfedge dst) {
    if (normals_on_) corner_normal_[idx(dst)] = corner_normal_[idx(src)];
    if (uvs_on_) corner_uv_[idx(dst)] = corner_uv_[idx(src)];
    if (colors_on_) corner_color_[idx(dst)] = corner_color_[idx(src)];
  };

  const Halfedge mb = new_edge(m, b);
  const Halfedge bm = opposite(mb);
  he_to_[idx(h)] = m;  // o keeps to_vertex a; its from_vertex is now m via to_vertex(h).

  if (h_inner) {
    const Face f = face(h);
    const Vertex c = to_vertex(hn);
    const Halfedge mc = new_edge(m, c);
    const Halfedge cm = opposite(mc);
    const Face g = new_face();
    copy_corner(h, mb);         // b in G keeps b's old corner value
    lerp_into(hp, h, cm);       // m in G
    copy_corner(hn, mc);        // c in F
    lerp_into(hp, h, h);        // m in F (last: h held b's value)
    link_face(f, h, mc, hp);
    link_face(g, mb, hn, cm);
  } else {
    he_face_[idx(mb)] = Face();
    he_next_[idx(h)] = mb;
    he_prev_[idx(mb)] = h;
    he_next_[idx(mb)] = hn;
    he_prev_[idx(hn)] = mb;
  }
  if (o_inner) {
    const Face f = face(o);
    const Vertex d = to_vertex(on);
    const Halfedge md = new_edge(m, d);
    const Halfedge dm = opposite(md);
    const Face g = new_face();
    lerp_into(o, op, dm);       // m in H (o points to a, op points to b)
    lerp_into(o, op, bm);       // m in G'
    copy_corner(on, md);        // d in G'
    link_face(f, o, on, dm);
    link_face(g, bm, md, op);
  } else {
    he_face_[idx(bm)] = Face();
    he_next_[idx(op)] = bm;
    he_prev_[idx(bm)] = op;
    he_next_[idx(bm)] = o;
    he_prev_[idx(o)] = bm;
  }
  // Outgoing halfedges: boundary ones first for boundary vertices.
  if (!o_inner) v_out_[idx(m)] = o;
  else v_out_[idx(m)] = mb;  // when h is the boundary side, mb is the boundary halfedge
  if (v_out_[idx(b)] == o) v_out_[idx(b)] = bm;
  return m;
}

Vertex SurfaceMesh::split_face(Face f, const Vec3& bary) {
  const auto hs = halfedges(f);  // h0: v2->v0 ... careful: vertices(f) = to_vertex(h0), ...
  const auto vs = vertices(f);   // vs[k] = to_vertex(hs[k])
  const Vertex m = add_vertex(bary[0] * position(vs[0]) + bary[1] * position(vs[1]) +
                              bary[2] * position(vs[2]));
  // hs[1]: vs[0] -> vs[1], hs[2]: vs[1] -> vs[2], hs[0]: vs[2] -> vs[0].
  const Halfedge m0 = new_edge(m, vs[0]), m1 = new_edge(m, vs[1]), m2 = new_edge(m, vs[2]);
  const Halfedge z0 = opposite(m0), z1 = opposite(m1), z2 = opposite(m2);  // vs[k] -> m
  auto interp = [&](auto& arr, Halfedge dst) {
    arr[idx(dst)] = bary[0] * arr[idx(hs[0])] + bary[1] * arr[idx(hs[1])] + bary[2] * arr[idx(hs[2])];
  };
  auto set_corner_m = [&](Halfedge dst) {
    if (normals_on_) {
      interp(corner_normal_, dst);
      if (corner_normal_[idx(dst)].norm() > 0) corner_normal_[idx(dst)].normalize();
    }
    if (uvs_on_) interp(corner_uv_, dst);
    if (colors_on_) interp(corner_color_, dst);
  };
  auto copy_corner = [&](Halfedge src, Halfedge dst) {
    if (normals_on_) corner_normal_[idx(dst)] = corner_normal_[idx(src)];
    if (uvs_on_) corner_uv_[idx(dst)] = corner_uv_[idx(src)];
    if (colors_on_) corner_color_[idx(dst)] = corner_color_[idx(src)];
  };
  set_corner_m(z0);
  set_corner_m(z1);
  set_corner_m(z2);
  copy_corner(hs[0], m0);  // corner at vs[0] in the face (vs[2], vs[0], m)... see links
  copy_corner(hs[1], m1);
  copy_corner(hs[2], m2);
  // f: (v0, v1, m) = hs[1] (v0->v1), z1 (v1->m), m0 (m->v0)
  // g1: (v1, v2, m) = hs[2], z2, m1       g2: (v2, v0, m) = hs[0], z0, m2
  const Face g1 = new_face(), g2 = new_face();
  link_face(f, hs[1], z1, m0);
  link_face(g1, hs[2], z2, m1);
  link_face(g2, hs[0], z0, m2);
  v_out_[idx(m)] = m0;
  return m;
}

void SurfaceMesh::check_integrity() const {
  auto fail = [](const std::string& what) { throw Error(ErrorCode::kInternal, "mesh integrity: " + what); };
  for (size_t i = 0; i < n_halfedges(); ++i) {
    Halfedge h(static_cast<int>(i));
    if (prev(next(h)) != h) fail("prev(next(h)) != h at halfedge " + std::to_string(i));
    if (from_vertex(next(h)) != to_vertex(h)) fail("next does not start at to_vertex, halfedge " + std::to_string(i));
    if (face(next(h)) != face(h)) fail("face differs along next at halfedge " + std::to_string(i));
    if (!is_boundary(h) && next(next(next(h))) != h) fail("face is not a triangle at halfedge " + std::to_string(i));
  }
  for (size_t f = 0; f < n_faces(); ++f)
    if (face(halfedge(Face(static_cast<int>(f)))) != Face(static_cast<int>(f)))
      fail("face " + std::to_string(f) + " halfedge points elsewhere");
  for (size_t v = 0; v < n_vertices(); ++v) {
    Halfedge h = halfedge(Vertex(static_cast<int>(v)));
    if (!h.is_valid()) continue;
    if (from_vertex(h) != Vertex(static_cast<int>(v))) fail("vertex " + std::to_string(v) + " outgoing halfedge wrong");
    for (Halfedge g : outgoing(Vertex(static_cast<int>(v))))
      if (is_boundary(g) && g != h) fail("vertex " + std::to_string(v) + " boundary halfedge is not halfedge(v)");
  }
}

}  // namespace polymorph
