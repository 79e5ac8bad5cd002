// Joining the planar overlays of all patches into one MergedMesh, and its invariants.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>

#include "polymorph/overlay/overlay.h"
#include "polymorph/overlay/predicates.h"

namespace polymorph {
namespace {

// Barycentric weights of a local triangle, reordered to SurfaceMesh::vertices(face), and the point.
// `patch` and `which` ("A" / "B") name the side in messages.
SurfacePoint to_surface_point(const SurfaceMesh& mesh, const MappedPatchSide& side, int tri, const Vec3& bary, int patch,
                              const char* which, Vec3& pos) {
  auto where = [&] { return "patch " + std::to_string(patch) + " mesh " + which; };
  if (tri < 0 || static_cast<size_t>(tri) >= side.triangles.size() || side.faces.size() != side.triangles.size())
    throw Error(ErrorCode::kOverlayFailed, where() + ": triangle " + std::to_string(tri) + " has no mesh face");
  const Face f = side.faces[static_cast<size_t>(tri)];
  if (!f.is_valid() || static_cast<size_t>(f.idx()) >= mesh.n_faces())
    throw Error(ErrorCode::kOverlayFailed, where() + ": triangle " + std::to_string(tri) + " names face " + std::to_string(f.idx()));
  const auto fv = mesh.vertices(f);
  SurfacePoint sp;
  sp.face = f;
  for (int k = 0; k < 3; ++k) {
    const int local = side.triangles[static_cast<size_t>(tri)][static_cast<size_t>(k)];
    const Vertex g = side.vertices[static_cast<size_t>(local)];
    int j = 0;
    while (j < 3 && fv[static_cast<size_t>(j)] != g) ++j;
    if (j == 3)
      throw Error(ErrorCode::kOverlayFailed, where() + ": triangle " + std::to_string(tri) + " does not match the corners of face " +
                                                  std::to_string(f.idx()));
    sp.bary[j] = bary[k];
  }
  pos = sp.bary[0] * mesh.position(fv[0]) + sp.bary[1] * mesh.position(fv[1]) + sp.bary[2] * mesh.position(fv[2]);
  return sp;
}

// Oriented 2-manifold check of a triangle list without building a halfedge mesh. The face
// corners are grouped by their vertex (CSR): corner k of face f is the directed edge
// t[k] -> t[k+1], stored at t[k] with the face's third vertex t[k+2]. A directed edge may occur
// once; its twin is the reverse edge; the faces around a vertex must form one fan.
struct Topology {
  bool manifold = false;
  size_t border_edges = 0;  // directed edges without a twin
  size_t isolated = 0;      // vertices in no face
  size_t edges = 0;         // undirected
  int components = 0;
  std::string problem;      // why it is not a manifold
};

Topology check_topology(size_t nv, const std::vector<std::array<int, 3>>& faces) {
  Topology top;
  const size_t nf = faces.size();
  for (size_t f = 0; f < nf; ++f) {
    const auto& t = faces[f];
    for (int v : t)
      if (v < 0 || static_cast<size_t>(v) >= nv) {
        top.problem = "face " + std::to_string(f) + " refers to vertex " + std::to_string(v) + " but the mesh has " +
                      std::to_string(nv) + " vertices";
        return top;
      }
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      top.problem = "face " + std::to_string(f) + " repeats a vertex (" + std::to_string(t[0]) + ", " + std::to_string(t[1]) +
                    ", " + std::to_string(t[2]) + ")";
      return top;
    }
  }
  // out[off[u] .. off[u+1]): (to << 32 | third) of the directed edges leaving u, sorted by `to`.
  std::vector<std::uint32_t> off(nv + 1, 0);
  for (const auto& t : faces)
    for (int v : t) ++off[static_cast<size_t>(v) + 1];
  for (size_t v = 0; v < nv; ++v) off[v + 1] += off[v];
  std::vector<std::uint64_t> out(3 * nf);
  {
    std::vector<std::uint32_t> fill(off.begin(), off.end() - 1);
    for (const auto& t : faces)
      for (size_t k = 0; k < 3; ++k)
        out[fill[static_cast<size_t>(t[k])]++] =
            static_cast<std::uint64_t>(t[(k + 1) % 3]) << 32 | static_cast<std::uint32_t>(t[(k + 2) % 3]);
  }
  auto to_of = [](std::uint64_t e) { return static_cast<std::uint32_t>(e >> 32); };
  auto third_of = [](std::uint64_t e) { return static_cast<std::uint32_t>(e); };
  // Slot of directed edge u -> w, or -1.
  auto find = [&](std::uint32_t u, std::uint32_t w) -> long {
    const std::uint64_t* lo = out.data() + off[u];
    const std::uint64_t* hi = out.data() + off[u + 1];
    const std::uint64_t* it = std::lower_bound(lo, hi, static_cast<std::uint64_t>(w) << 32);
    return it != hi && to_of(*it) == w ? it - out.data() : -1;
  };
  for (size_t u = 0; u < nv; ++u) std::sort(out.begin() + off[u], out.begin() + off[u + 1]);
  for (size_t u = 0; u < nv; ++u) {
    for (std::uint32_t i = off[u]; i + 1 < off[u + 1]; ++i)
      if (to_of(out[i]) == to_of(out[i + 1])) {
        const std::uint32_t w = to_of(out[i]);
        top.problem = "edge (" + std::to_string(u) + ", " + std::to_string(w) + ") " +
                      (find(w, static_cast<std::uint32_t>(u)) >= 0 ? std::string("is shared by more than two faces")
                                                                   : std::string("has the same direction in two faces (flipped neighbour)"));
        return top;
      }
  }
  // Fans: next(u -> w, third x) = u -> x, the following corner around u. A fan starts at an edge
  // whose reverse is missing (a border); a closed fan starts anywhere. One fan must visit all.
  for (std::uint32_t u = 0; u < nv; ++u) {
    const std::uint32_t deg = off[u + 1] - off[u];
    if (deg == 0) {
      ++top.isolated;
      continue;
    }
    long start = -1;
    int starts = 0;
    for (std::uint32_t i = off[u]; i < off[u + 1]; ++i)
      if (find(to_of(out[i]), u) < 0) {
        ++starts;
        start = i;
      }
    top.border_edges += static_cast<size_t>(starts);
    if (starts > 1) {
      top.problem = "vertex " + std::to_string(u) + " joins " + std::to_string(starts) + " separate fans of faces (non-manifold vertex)";
      return top;
    }
    if (start < 0) start = off[u];
    std::uint32_t visited = 0;
    long e = start;
    do {
      ++visited;
      e = find(u, third_of(out[static_cast<size_t>(e)]));
    } while (e >= 0 && e != start && visited <= deg);
    if (visited != deg) {
      top.problem = "vertex " + std::to_string(u) + " joins several fans of faces (non-manifold vertex)";
      return top;
    }
  }
  top.manifold = true;
  top.edges = (3 * nf - top.border_edges) / 2 + top.border_edges;
  // Components over faces.
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int x) {
    while (parent[static_cast<size_t>(x)] != x) x = parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
    return x;
  };
  for (const auto& t : faces) {
    parent[static_cast<size_t>(root(t[1]))] = root(t[0]);
    parent[static_cast<size_t>(root(t[2]))] = root(t[0]);
  }
  for (size_t v = 0; v < nv; ++v)
    if (off[v + 1] > off[v] && root(static_cast<int>(v)) == static_cast<int>(v)) ++top.components;
  return top;
}

}  // namespace

MergedMeshBuilder::MergedMeshBuilder(const Decomposition& d) : d_(&d) {
  feature_of_a_.assign(d.mesh_a.n_vertices(), -1);
  for (size_t i = 0; i < d.feature_a.size(); ++i)
    if (d.feature_a[i].is_valid() && static_cast<size_t>(d.feature_a[i].idx()) < feature_of_a_.size())
      feature_of_a_[static_cast<size_t>(d.feature_a[i].idx())] = static_cast<int>(i);
}

MergedPatchPart MergedMeshBuilder::prepare(const PatchMap& map, const PlanarOverlay& ov) const {
  const Decomposition& d = *d_;
  if (map.a.vertices.size() != map.a.uv.size() || map.b.vertices.size() != map.b.uv.size())
    throw Error(ErrorCode::kOverlayFailed, "patch " + std::to_string(map.patch) + ": vertex and uv arrays differ in size");
  MergedPatchPart part;
  part.patch = map.patch;
  MergedMesh& M = part.mesh;
  const size_t nv = ov.vertices.size(), nf = ov.triangles.size();
  M.on_a.resize(nv);
  M.on_b.resize(nv);
  M.pos_a.resize(nv);
  M.pos_b.resize(nv);
  M.origin.resize(nv);
  M.vertex_a.resize(nv);
  M.vertex_b.resize(nv);
  M.uv.resize(nv);
  M.feature.resize(nv);
  M.chain.resize(nv);
  M.chain_t.resize(nv);
  M.patch.resize(nv);
  part.border_key.resize(nv);
  const std::uint64_t nb1 = d.mesh_b.n_vertices() + 1;
  for (size_t i = 0; i < nv; ++i) {
    const PlanarVertex& pv = ov.vertices[i];
    const int ga = pv.a >= 0 ? map.a.vertices[static_cast<size_t>(pv.a)].idx() : -1;
    const int gb = pv.b >= 0 ? map.b.vertices[static_cast<size_t>(pv.b)].idx() : -1;
    part.border_key[i] = pv.side >= 0 ? static_cast<std::uint64_t>(ga + 1) * nb1 + static_cast<std::uint64_t>(gb + 1)
                                      : MergedPatchPart::kInterior;
    M.on_a[i] = to_surface_point(d.mesh_a, map.a, pv.a_tri, pv.a_bary, map.patch, "A", M.pos_a[i]);
    M.on_b[i] = to_surface_point(d.mesh_b, map.b, pv.b_tri, pv.b_bary, map.patch, "B", M.pos_b[i]);
    M.origin[i] = pv.origin;
    M.vertex_a[i] = ga;
    M.vertex_b[i] = gb;
    M.uv[i] = pv.uv;
    const int feature = ga >= 0 ? feature_of_a_[static_cast<size_t>(ga)] : -1;
    M.feature[i] = pv.side >= 0 ? feature : -1;
    const bool on_chain = pv.side >= 0 && feature < 0;
    M.chain[i] = on_chain ? map.sides[static_cast<size_t>(pv.side)].chain : -1;
    M.chain_t[i] = on_chain ? pv.t : 0.0;
    M.patch[i] = pv.side >= 0 ? -1 : map.patch;
  }
  M.faces = ov.triangles;
  M.face_patch.assign(nf, map.patch);
  // The input faces holding each merged face: its cell's A and B triangles.
  if (ov.triangle_a.size() != nf || ov.triangle_b.size() != nf || map.a.faces.size() != map.a.triangles.size() ||
      map.b.faces.size() != map.b.triangles.size())
    throw Error(ErrorCode::kOverlayFailed, "patch " + std::to_string(map.patch) + ": overlay triangles lack their input cells");
  M.face_a.resize(nf);
  M.face_b.resize(nf);
  for (size_t f = 0; f < nf; ++f) {
    const int ta = ov.triangle_a[f], tb = ov.triangle_b[f];
    if (ta < 0 || static_cast<size_t>(ta) >= map.a.faces.size() || tb < 0 || static_cast<size_t>(tb) >= map.b.faces.size())
      throw Error(ErrorCode::kOverlayFailed, "patch " + std::to_string(map.patch) + ": overlay triangle " + std::to_string(f) +
                                                 " names an input triangle out of range");
    M.face_a[f] = map.a.faces[static_cast<size_t>(ta)];
    M.face_b[f] = map.b.faces[static_cast<size_t>(tb)];
  }
  M.face_uv.resize(nf);
  for (size_t f = 0; f < nf; ++f) {
    const auto& t = ov.triangles[f];
    M.face_uv[f] = {ov.vertices[static_cast<size_t>(t[0])].uv, ov.vertices[static_cast<size_t>(t[1])].uv,
                    ov.vertices[static_cast<size_t>(t[2])].uv};
  }
  return part;
}

namespace {

// Grows v geometrically to hold `extra` more elements.
template <class T>
void reserve_more(std::vector<T>& v, size_t extra) {
  const size_t need = v.size() + extra;
  if (need > v.capacity()) v.reserve(std::max(need, 2 * v.capacity()));
}

}  // namespace

void MergedMeshBuilder::add(const MergedPatchPart& part) {
  const MergedMesh& P = part.mesh;
  MergedMesh& M = mesh_;
  const size_t nv = P.n_vertices();
  if (part.border_key.size() != nv) throw Error(ErrorCode::kOverlayFailed, "patch " + std::to_string(part.patch) + ": part has no border keys");
  std::vector<int> gid(nv, -1);
  for (auto* v : {&M.vertex_a, &M.vertex_b, &M.feature, &M.chain, &M.patch}) reserve_more(*v, nv);
  reserve_more(M.on_a, nv);
  reserve_more(M.on_b, nv);
  reserve_more(M.pos_a, nv);
  reserve_more(M.pos_b, nv);
  reserve_more(M.origin, nv);
  reserve_more(M.uv, nv);
  reserve_more(M.chain_t, nv);
  for (size_t i = 0; i < nv; ++i) {
    if (part.border_key[i] != MergedPatchPart::kInterior) {
      auto [it, inserted] = border_ids_.try_emplace(part.border_key[i], static_cast<int>(M.n_vertices()));
      if (!inserted) {
        gid[i] = it->second;
        continue;
      }
    }
    gid[i] = static_cast<int>(M.n_vertices());
    M.on_a.push_back(P.on_a[i]);
    M.on_b.push_back(P.on_b[i]);
    M.pos_a.push_back(P.pos_a[i]);
    M.pos_b.push_back(P.pos_b[i]);
    M.origin.push_back(P.origin[i]);
    M.vertex_a.push_back(P.vertex_a[i]);
    M.vertex_b.push_back(P.vertex_b[i]);
    M.uv.push_back(P.uv[i]);
    M.feature.push_back(P.feature[i]);
    M.chain.push_back(P.chain[i]);
    M.chain_t.push_back(P.chain_t[i]);
    M.patch.push_back(P.patch[i]);
  }
  const size_t nf = P.n_faces();
  reserve_more(M.faces, nf);
  reserve_more(M.face_patch, nf);
  reserve_more(M.face_uv, nf);
  reserve_more(M.face_a, nf);
  reserve_more(M.face_b, nf);
  for (const auto& t : P.faces) {
    for (int c : t)
      if (c < 0 || static_cast<size_t>(c) >= nv)
        throw Error(ErrorCode::kOverlayFailed, "patch " + std::to_string(part.patch) + ": a triangle uses vertex " + std::to_string(c) +
                                                   " of " + std::to_string(nv));
    M.faces.push_back({gid[static_cast<size_t>(t[0])], gid[static_cast<size_t>(t[1])], gid[static_cast<size_t>(t[2])]});
  }
  M.face_patch.insert(M.face_patch.end(), P.face_patch.begin(), P.face_patch.end());
  M.face_uv.insert(M.face_uv.end(), P.face_uv.begin(), P.face_uv.end());
  if (P.face_a.size() != nf || P.face_b.size() != nf)
    throw Error(ErrorCode::kOverlayFailed, "patch " + std::to_string(part.patch) + ": part lacks the input faces of its triangles");
  M.face_a.insert(M.face_a.end(), P.face_a.begin(), P.face_a.end());
  M.face_b.insert(M.face_b.end(), P.face_b.begin(), P.face_b.end());
}

void MergedMeshBuilder::add(const PatchMap& map, const PlanarOverlay& ov) { add(prepare(map, ov)); }

MergedMesh merge_patches(const Decomposition& d, const std::vector<PatchMap>& maps, const OverlayOptions& opt) {
  MergedMeshBuilder builder(d);
  for (const PatchMap& map : maps) builder.add(map, overlay_patch(map, opt));
  return builder.take();
}

MergedInvariants check_merged(const Decomposition& d, const MergedMesh& m) {
  MergedInvariants inv;
  auto note = [&](const std::string& problem) {
    if (inv.problem.empty()) inv.problem = problem;
  };
  const auto euler = [](const SurfaceMesh& s) {
    return static_cast<long>(s.n_vertices()) - static_cast<long>(s.n_edges()) + static_cast<long>(s.n_faces());
  };
  inv.expected_genus = static_cast<int>((2 - euler(d.mesh_a)) / 2);
  const size_t input_faces = input_face_count(d);
  inv.size_ratio = input_faces > 0 ? static_cast<double>(m.n_faces()) / static_cast<double>(input_faces) : 0.0;

  // Topology.
  const Topology top = check_topology(m.n_vertices(), m.faces);
  if (top.manifold) {
    inv.manifold = true;
    inv.closed = top.border_edges == 0 && top.isolated == 0;
    if (top.border_edges > 0) note("merged mesh has a border");
    if (top.isolated > 0) note("merged mesh has " + std::to_string(top.isolated) + " vertices in no face");
    inv.components = top.components;
    if (top.components != 1) note("merged mesh has " + std::to_string(top.components) + " components");
    const long chi = static_cast<long>(m.n_vertices()) - static_cast<long>(top.edges) + static_cast<long>(m.n_faces());
    inv.genus = static_cast<int>((2 * top.components - chi) / 2);
    if (inv.genus != inv.expected_genus)
      note("merged mesh has genus " + std::to_string(inv.genus) + ", the inputs " + std::to_string(inv.expected_genus));
  } else {
    inv.manifold = false;
    note("merged mesh is not an oriented manifold: " + top.problem);
  }

  // Areas at both embeddings.
  auto area_of = [&](const std::vector<Vec3>& pos) {
    double sum = 0;
    for (const auto& f : m.faces) {
      // A face naming a vertex out of range is already reported by the topology check.
      if (std::any_of(f.begin(), f.end(), [&](int v) { return v < 0 || static_cast<size_t>(v) >= pos.size(); })) continue;
      sum += 0.5 * (pos[static_cast<size_t>(f[1])] - pos[static_cast<size_t>(f[0])])
                       .cross(pos[static_cast<size_t>(f[2])] - pos[static_cast<size_t>(f[0])])
                       .norm();
    }
    return sum;
  };
  inv.area_a = area_of(m.pos_a);
  inv.area_b = area_of(m.pos_b);
  const double ref_a = d.mesh_a.surface_area(), ref_b = d.mesh_b.surface_area();
  inv.area_error_a = ref_a > 0 ? std::abs(inv.area_a - ref_a) / ref_a : 1.0;
  inv.area_error_b = ref_b > 0 ? std::abs(inv.area_b - ref_b) / ref_b : 1.0;
  if (!(inv.area_error_a < 1e-9)) note("merged area at A differs from A's by " + std::to_string(inv.area_error_a) + " (relative)");
  if (!(inv.area_error_b < 1e-9)) note("merged area at B differs from B's by " + std::to_string(inv.area_error_b) + " (relative)");

  // Every input vertex appears.
  auto missing = [&](const std::vector<int>& ids, size_t n) {
    std::vector<char> seen(n, 0);
    for (int v : ids)
      if (v >= 0 && static_cast<size_t>(v) < n) seen[static_cast<size_t>(v)] = 1;
    return static_cast<int>(std::count(seen.begin(), seen.end(), 0));
  };
  inv.missing_vertices_a = missing(m.vertex_a, d.mesh_a.n_vertices());
  inv.missing_vertices_b = missing(m.vertex_b, d.mesh_b.n_vertices());
  if (inv.missing_vertices_a > 0) note(std::to_string(inv.missing_vertices_a) + " vertices of A are missing");
  if (inv.missing_vertices_b > 0) note(std::to_string(inv.missing_vertices_b) + " vertices of B are missing");

  // 2D triangles.
  inv.flips_2d = 0;
  for (const auto& t : m.face_uv)
    if (overlay::orient2d(t[0], t[1], t[2]) <= 0) ++inv.flips_2d;
  if (m.face_uv.size() != m.faces.size()) note("merged mesh lacks per-face polygon positions");
  if (inv.flips_2d > 0) note(std::to_string(inv.flips_2d) + " merged triangles are inverted or of zero area in their polygon");
  return inv;
}

}  // namespace polymorph
