// Joining the planar overlays of all patches into one MergedMesh, and its invariants.

#include <cmath>
#include <numeric>
#include <string>

#include "polymorph/overlay/overlay.h"
#include "polymorph/overlay/predicates.h"

namespace polymorph {
namespace {

// Barycentric weights of a local triangle, reordered to SurfaceMesh::vertices(face), and the point.
SurfacePoint to_surface_point(const SurfaceMesh& mesh, const MappedPatchSide& side, int tri, const Vec3& bary,
                              const std::string& where, Vec3& pos) {
  if (tri < 0 || static_cast<size_t>(tri) >= side.triangles.size() || side.faces.size() != side.triangles.size())
    throw Error(ErrorCode::kOverlayFailed, where + ": triangle " + std::to_string(tri) + " has no mesh face");
  const Face f = side.faces[static_cast<size_t>(tri)];
  if (!f.is_valid() || static_cast<size_t>(f.idx()) >= mesh.n_faces())
    throw Error(ErrorCode::kOverlayFailed, where + ": triangle " + std::to_string(tri) + " names face " + std::to_string(f.idx()));
  const auto fv = mesh.vertices(f);
  SurfacePoint sp;
  sp.face = f;
  for (int k = 0; k < 3; ++k) {
    const int local = side.triangles[static_cast<size_t>(tri)][static_cast<size_t>(k)];
    const Vertex g = side.vertices[static_cast<size_t>(local)];
    int j = 0;
    while (j < 3 && fv[static_cast<size_t>(j)] != g) ++j;
    if (j == 3)
      throw Error(ErrorCode::kOverlayFailed, where + ": triangle " + std::to_string(tri) + " does not match the corners of face " +
                                                  std::to_string(f.idx()));
    sp.bary[j] = bary[k];
  }
  pos = sp.bary[0] * mesh.position(fv[0]) + sp.bary[1] * mesh.position(fv[1]) + sp.bary[2] * mesh.position(fv[2]);
  return sp;
}

}  // namespace

MergedMeshBuilder::MergedMeshBuilder(const Decomposition& d) : d_(&d) {
  feature_of_a_.assign(d.mesh_a.n_vertices(), -1);
  for (size_t i = 0; i < d.feature_a.size(); ++i)
    if (d.feature_a[i].is_valid() && static_cast<size_t>(d.feature_a[i].idx()) < feature_of_a_.size())
      feature_of_a_[static_cast<size_t>(d.feature_a[i].idx())] = static_cast<int>(i);
}

void MergedMeshBuilder::add(const PatchMap& map, const PlanarOverlay& ov) {
  const Decomposition& d = *d_;
  const std::string where = "patch " + std::to_string(map.patch);
  if (map.a.vertices.size() != map.a.uv.size() || map.b.vertices.size() != map.b.uv.size())
    throw Error(ErrorCode::kOverlayFailed, where + ": vertex and uv arrays differ in size");
  MergedMesh& M = mesh_;
  const std::uint64_t nb1 = d.mesh_b.n_vertices() + 1;
  std::vector<int> gid(ov.vertices.size(), -1);
  for (size_t i = 0; i < ov.vertices.size(); ++i) {
    const PlanarVertex& pv = ov.vertices[i];
    const int ga = pv.a >= 0 ? map.a.vertices[static_cast<size_t>(pv.a)].idx() : -1;
    const int gb = pv.b >= 0 ? map.b.vertices[static_cast<size_t>(pv.b)].idx() : -1;
    if (pv.side >= 0) {
      const std::uint64_t key = static_cast<std::uint64_t>(ga + 1) * nb1 + static_cast<std::uint64_t>(gb + 1);
      auto it = border_ids_.find(key);
      if (it != border_ids_.end()) {
        gid[i] = it->second;
        continue;
      }
      border_ids_.emplace(key, static_cast<int>(M.n_vertices()));
    }
    gid[i] = static_cast<int>(M.n_vertices());
    Vec3 pa, pb;
    M.on_a.push_back(to_surface_point(d.mesh_a, map.a, pv.a_tri, pv.a_bary, where + " mesh A", pa));
    M.on_b.push_back(to_surface_point(d.mesh_b, map.b, pv.b_tri, pv.b_bary, where + " mesh B", pb));
    M.pos_a.push_back(pa);
    M.pos_b.push_back(pb);
    M.origin.push_back(pv.origin);
    M.vertex_a.push_back(ga);
    M.vertex_b.push_back(gb);
    M.uv.push_back(pv.uv);
    const int feature = ga >= 0 ? feature_of_a_[static_cast<size_t>(ga)] : -1;
    M.feature.push_back(pv.side >= 0 ? feature : -1);
    const bool on_chain = pv.side >= 0 && feature < 0;
    M.chain.push_back(on_chain ? map.sides[static_cast<size_t>(pv.side)].chain : -1);
    M.chain_t.push_back(on_chain ? pv.t : 0.0);
    M.patch.push_back(pv.side >= 0 ? -1 : map.patch);
  }
  for (const auto& t : ov.triangles) {
    M.faces.push_back({gid[static_cast<size_t>(t[0])], gid[static_cast<size_t>(t[1])], gid[static_cast<size_t>(t[2])]});
    M.face_patch.push_back(map.patch);
    M.face_uv.push_back({ov.vertices[static_cast<size_t>(t[0])].uv, ov.vertices[static_cast<size_t>(t[1])].uv,
                         ov.vertices[static_cast<size_t>(t[2])].uv});
  }
}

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
  const size_t input_faces = d.mesh_a.n_faces() + d.mesh_b.n_faces();
  inv.size_ratio = input_faces > 0 ? static_cast<double>(m.n_faces()) / static_cast<double>(input_faces) : 0.0;

  // Topology.
  try {
    const SurfaceMesh s = SurfaceMesh::from_triangles(m.pos_a, m.faces);
    inv.manifold = true;
    bool closed = true;
    for (size_t h = 0; h < s.n_halfedges() && closed; ++h)
      if (s.is_boundary(Halfedge(static_cast<int>(h)))) closed = false;
    size_t isolated = 0;
    for (size_t v = 0; v < s.n_vertices(); ++v)
      if (s.is_isolated(Vertex(static_cast<int>(v)))) ++isolated;
    inv.closed = closed && isolated == 0;
    if (!closed) note("merged mesh has a border");
    if (isolated > 0) note("merged mesh has " + std::to_string(isolated) + " vertices in no face");
    // Components over faces.
    std::vector<int> parent(s.n_vertices());
    std::iota(parent.begin(), parent.end(), 0);
    auto find = [&](int x) {
      while (parent[static_cast<size_t>(x)] != x) x = parent[static_cast<size_t>(x)] = parent[static_cast<size_t>(parent[static_cast<size_t>(x)])];
      return x;
    };
    for (const auto& f : m.faces) {
      parent[static_cast<size_t>(find(f[1]))] = find(f[0]);
      parent[static_cast<size_t>(find(f[2]))] = find(f[0]);
    }
    int comps = 0;
    for (size_t v = 0; v < s.n_vertices(); ++v)
      if (!s.is_isolated(Vertex(static_cast<int>(v))) && find(static_cast<int>(v)) == static_cast<int>(v)) ++comps;
    inv.components = comps;
    if (comps != 1) note("merged mesh has " + std::to_string(comps) + " components");
    inv.genus = static_cast<int>((2 * comps - euler(s)) / 2);
    if (inv.genus != inv.expected_genus)
      note("merged mesh has genus " + std::to_string(inv.genus) + ", the inputs " + std::to_string(inv.expected_genus));
  } catch (const Error& e) {
    inv.manifold = false;
    note(std::string("merged mesh is not an oriented manifold: ") + e.what());
  }

  // Areas at both embeddings.
  auto area_of = [&](const std::vector<Vec3>& pos) {
    double sum = 0;
    for (const auto& f : m.faces)
      sum += 0.5 * (pos[static_cast<size_t>(f[1])] - pos[static_cast<size_t>(f[0])])
                       .cross(pos[static_cast<size_t>(f[2])] - pos[static_cast<size_t>(f[0])])
                       .norm();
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
