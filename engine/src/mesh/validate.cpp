#include "polymorph/mesh/validate.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

namespace polymorph {

namespace {

class UnionFind {
 public:
  UnionFind() = default;
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<uint32_t> parent_;
};

std::string edge_name(int a, int b) {
  std::string s(1, '(');
  s += std::to_string(a);
  s += ", ";
  s += std::to_string(b);
  s += ')';
  return s;
}

std::string plural(size_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

// A directed edge use: face f's side from vertex a to vertex b (a, b < 2^31).
struct EdgeUse {
  uint64_t key;    // min << 32 | max
  uint32_t face;
  uint8_t side;    // k: from corner k to corner k+1
  bool forward;    // a < b
};

}  // namespace

bool MeshReport::has(ErrorCode c) const {
  return std::any_of(problems.begin(), problems.end(), [&](const MeshProblem& p) { return p.code == c; });
}

nlohmann::json MeshReport::to_json() const {
  nlohmann::json probs = nlohmann::json::array();
  for (const auto& p : problems)
    probs.push_back({{"code", std::string(error_code_name(p.code))}, {"message", p.message}, {"details", p.details}});
  nlohmann::json j = {
      {"vertices", vertices},
      {"faces", faces},
      {"edges", edges},
      {"genus", genus >= 0 ? nlohmann::json(genus) : nlohmann::json(nullptr)},
      {"closed", closed},
      {"manifold", manifold},
      {"oriented", oriented},
      {"components", components},
      {"euler", euler},
      {"boundary_edges", boundary_edges},
      {"boundary_loops", boundary_loops},
      {"area", area},
      {"bbox", {{"min", {bbox_min.x(), bbox_min.y(), bbox_min.z()}}, {"max", {bbox_max.x(), bbox_max.y(), bbox_max.z()}}}},
      {"welded_vertices", welded_vertices},
      {"unreferenced_vertices", unreferenced_vertices},
      {"usable", usable()},
      {"problems", probs},
  };
  return j;
}

void MeshReport::throw_if_unusable() const {
  if (problems.empty()) return;
  const MeshProblem& p = problems.front();
  nlohmann::json details = p.details;
  if (details.is_object()) details["problems"] = problems.size();
  throw Error(p.code, p.message, details);
}

namespace {

// Orientation constraint between neighbouring faces: same (0) or opposite (1) flip.
struct Link {
  uint32_t f1, f2;
  uint8_t flip;
};

// What validate() works out, one check after the other; each step reads the input and the
// fields of the steps before it, and fills in its own (and the report's).
struct Validation {
  Validation(const MeshData& data, MeshReport& report)
      : d(data), r(report), n(data.positions.size()), nf(data.triangles.size()) {}
  const MeshData& d;
  MeshReport& r;
  const size_t n, nf;  // vertices, faces of the input
  // check_face_ids
  std::vector<char> face_ok, used;
  size_t bad_index = 0, first_bad_index = 0;
  size_t repeated = 0, first_repeated = 0;
  // measure_coordinates
  size_t non_finite = 0, first_non_finite = 0;
  size_t zero_area = 0, first_zero_area = 0;
  // sort_edge_uses, link_edges
  std::vector<EdgeUse> uses;
  UnionFind corners, pieces, boundary;
  std::vector<Link> links;
  size_t non_manifold_edges = 0, inconsistent = 0;
  uint64_t first_nm_key = 0, first_inc_key = 0, first_boundary_key = 0;
  size_t first_nm_count = 0;
  uint32_t inc_f1 = 0, inc_f2 = 0;
  std::vector<char> on_boundary;
  // find_split_vertices, check_orientable
  size_t non_manifold_vertices = 0;
  uint32_t first_nm_vertex = 0;
  bool orientable = true;
};

// Faces with ids out of range or repeated are reported and left out of the topology.
void check_face_ids(Validation& v) {
  const MeshData& d = v.d;
  v.face_ok.assign(v.nf, 1);
  v.used.assign(v.n, 0);
  for (size_t f = 0; f < v.nf; ++f) {
    const auto& t = d.triangles[f];
    bool in_range = true;
    for (int x : t)
      if (x < 0 || static_cast<size_t>(x) >= v.n) in_range = false;
    if (!in_range) {
      if (v.bad_index++ == 0) v.first_bad_index = f;
      v.face_ok[f] = 0;
      continue;
    }
    for (int x : t) v.used[static_cast<size_t>(x)] = 1;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      if (v.repeated++ == 0) v.first_repeated = f;
      v.face_ok[f] = 0;
    }
  }
  v.r.faces = v.nf;
  v.r.vertices = static_cast<size_t>(std::count(v.used.begin(), v.used.end(), 1));
  v.r.unreferenced_vertices = v.n - v.r.vertices;
}

// Coordinates, bounding box, area.
void measure_coordinates(Validation& v) {
  const MeshData& d = v.d;
  MeshReport& r = v.r;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (size_t i = 0; i < v.n; ++i) {
    if (!v.used[i]) continue;
    const Vec3& p = d.positions[i];
    if (!p.allFinite()) {
      if (v.non_finite++ == 0) v.first_non_finite = i;
      continue;
    }
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (v.non_finite < r.vertices) {
    r.bbox_min = lo;
    r.bbox_max = hi;
  }
  const double diag2 = (r.bbox_max - r.bbox_min).squaredNorm();
  for (size_t f = 0; f < v.nf; ++f) {
    if (!v.face_ok[f]) continue;
    const auto& t = d.triangles[f];
    const Vec3& a = d.positions[static_cast<size_t>(t[0])];
    const Vec3& b = d.positions[static_cast<size_t>(t[1])];
    const Vec3& c = d.positions[static_cast<size_t>(t[2])];
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (!std::isfinite(area)) continue;
    r.area += area;
    if (area <= 1e-14 * diag2) {
      if (v.zero_area++ == 0) v.first_zero_area = f;
    }
  }
}

// Edges: sort the directed uses by undirected key (then face): bucketed by the smaller
// vertex (a counting sort that keeps face order), then each small bucket sorted.
void sort_edge_uses(Validation& v) {
  const MeshData& d = v.d;
  std::vector<uint32_t> start(v.n + 1, 0);
  size_t n_uses = 0;
  for (size_t f = 0; f < v.nf; ++f) {
    if (!v.face_ok[f]) continue;
    const auto& t = d.triangles[f];
    for (size_t k = 0; k < 3; ++k) ++start[static_cast<size_t>(std::min(t[k], t[(k + 1) % 3])) + 1];
    n_uses += 3;
  }
  for (size_t i = 0; i < v.n; ++i) start[i + 1] += start[i];
  v.uses.resize(n_uses);
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (size_t f = 0; f < v.nf; ++f) {
    if (!v.face_ok[f]) continue;
    const auto& t = d.triangles[f];
    for (uint8_t k = 0; k < 3; ++k) {
      const uint32_t a = static_cast<uint32_t>(t[k]), b = static_cast<uint32_t>(t[(k + 1) % 3]);
      const uint64_t key = static_cast<uint64_t>(std::min(a, b)) << 32 | std::max(a, b);
      v.uses[fill[std::min(a, b)]++] = {key, static_cast<uint32_t>(f), k, a < b};
    }
  }
  const auto before = [](const EdgeUse& x, const EdgeUse& y) { return x.key != y.key ? x.key < y.key : x.face < y.face; };
  for (size_t i = 0; i < v.n; ++i)
    if (start[i + 1] - start[i] > 1) std::sort(v.uses.begin() + start[i], v.uses.begin() + start[i + 1], before);
}

// The corner of face f at vertex x (corner 3f+k sits at vertex t[k]).
uint32_t corner_at(const MeshData& d, uint32_t f, uint32_t x) {
  const auto& t = d.triangles[f];
  uint32_t k = 0;
  while (k < 2 && static_cast<uint32_t>(t[k]) != x) ++k;
  return 3 * f + k;
}

// One pass over the sorted edge uses: counts edges, boundary and non-manifold edges, joins the
// pieces, boundary loops and corner fans, and records the orientation links across manifold
// edges.
void link_edges(Validation& v) {
  MeshReport& r = v.r;
  const auto& uses = v.uses;
  v.corners = UnionFind(v.nf * 3);
  v.pieces = UnionFind(v.n);
  v.boundary = UnionFind(v.n);
  v.links.reserve(v.nf * 3 / 2);
  v.on_boundary.assign(v.n, 0);
  for (size_t i = 0; i < uses.size();) {
    size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    const size_t count = j - i;
    const uint32_t a = static_cast<uint32_t>(uses[i].key >> 32), b = static_cast<uint32_t>(uses[i].key & 0xFFFFFFFFu);
    ++r.edges;
    v.pieces.unite(a, b);
    if (count == 1) {
      if (r.boundary_edges++ == 0) v.first_boundary_key = uses[i].key;
      v.boundary.unite(a, b);
      v.on_boundary[a] = v.on_boundary[b] = 1;
    } else if (count == 2) {
      const EdgeUse& u = uses[i];
      const EdgeUse& w = uses[i + 1];
      const uint8_t flip = u.forward == w.forward ? 1 : 0;
      if (flip && v.inconsistent++ == 0) {
        v.first_inc_key = u.key;
        v.inc_f1 = u.face;
        v.inc_f2 = w.face;
      }
      v.links.push_back({u.face, w.face, flip});
      v.corners.unite(corner_at(v.d, u.face, a), corner_at(v.d, w.face, a));
      v.corners.unite(corner_at(v.d, u.face, b), corner_at(v.d, w.face, b));
    } else {
      if (v.non_manifold_edges++ == 0) {
        v.first_nm_key = uses[i].key;
        v.first_nm_count = count;
      }
    }
    i = j;
  }
}

// Vertex fans: a vertex whose corners fall into more than one group (fan) is non-manifold.
void find_split_vertices(Validation& v) {
  std::vector<uint32_t> first_fan(v.n, UINT32_MAX);
  std::vector<char> split_vertex(v.n, 0);
  for (size_t f = 0; f < v.nf; ++f) {
    if (!v.face_ok[f]) continue;
    for (uint32_t k = 0; k < 3; ++k) {
      const size_t x = static_cast<size_t>(v.d.triangles[f][k]);
      const uint32_t root = v.corners.find(static_cast<uint32_t>(3 * f + k));
      if (first_fan[x] == UINT32_MAX) first_fan[x] = root;
      else if (root != first_fan[x]) split_vertex[x] = 1;
    }
  }
  for (size_t x = 0; x < v.n; ++x)
    if (split_vertex[x] && v.non_manifold_vertices++ == 0) v.first_nm_vertex = static_cast<uint32_t>(x);
}

// Orientability: propagate flips over manifold edges.
void check_orientable(Validation& v) {
  const size_t nf = v.nf;
  std::vector<uint32_t> off(nf + 1, 0);
  for (const Link& l : v.links) {
    ++off[l.f1 + 1];
    ++off[l.f2 + 1];
  }
  for (size_t f = 0; f < nf; ++f) off[f + 1] += off[f];
  std::vector<std::pair<uint32_t, uint8_t>> adj(off[nf]);
  std::vector<uint32_t> fill(off.begin(), off.end() - 1);
  for (const Link& l : v.links) {
    adj[fill[l.f1]++] = {l.f2, l.flip};
    adj[fill[l.f2]++] = {l.f1, l.flip};
  }
  bool& orientable = v.orientable;
  std::vector<int8_t> sign(nf, 0);
  std::vector<uint32_t> stack;
  for (size_t s = 0; s < nf && orientable; ++s) {
    if (!v.face_ok[s] || sign[s]) continue;
    sign[s] = 1;
    stack.push_back(static_cast<uint32_t>(s));
    while (!stack.empty() && orientable) {
      const uint32_t f = stack.back();
      stack.pop_back();
      for (uint32_t e = off[f]; e < off[f + 1]; ++e) {
        const auto [g, flip] = adj[e];
        const int8_t want = flip ? static_cast<int8_t>(-sign[f]) : sign[f];
        if (!sign[g]) {
          sign[g] = want;
          stack.push_back(g);
        } else if (sign[g] != want) {
          orientable = false;
          break;
        }
      }
    }
  }
}

// Components and boundary loops.
void count_components_and_loops(Validation& v) {
  std::vector<char> root_seen(v.n, 0);
  for (size_t x = 0; x < v.n; ++x) {
    if (!v.used[x]) continue;
    const uint32_t root = v.pieces.find(static_cast<uint32_t>(x));
    if (!root_seen[root]) {
      root_seen[root] = 1;
      ++v.r.components;
    }
  }
  std::fill(root_seen.begin(), root_seen.end(), 0);
  for (size_t x = 0; x < v.n; ++x) {
    if (!v.on_boundary[x]) continue;
    const uint32_t root = v.boundary.find(static_cast<uint32_t>(x));
    if (!root_seen[root]) {
      root_seen[root] = 1;
      ++v.r.boundary_loops;
    }
  }
}

// Euler characteristic, the manifold / closed / oriented flags and the genus.
void summarize_topology(Validation& v) {
  MeshReport& r = v.r;
  const size_t valid_faces = static_cast<size_t>(std::count(v.face_ok.begin(), v.face_ok.end(), 1));
  r.euler = static_cast<long>(r.vertices) - static_cast<long>(r.edges) + static_cast<long>(valid_faces);
  r.manifold = v.non_manifold_edges == 0 && v.non_manifold_vertices == 0 && v.bad_index == 0 && v.repeated == 0;
  r.closed = r.boundary_edges == 0 && v.non_manifold_edges == 0;
  r.oriented = v.inconsistent == 0 && r.manifold;
  r.orientable = v.orientable && r.manifold;
  if (r.manifold && r.orientable) {
    const long twice_g = 2 * static_cast<long>(r.components) - static_cast<long>(r.boundary_loops) - r.euler;
    if (twice_g >= 0 && twice_g % 2 == 0) r.genus = static_cast<int>(twice_g / 2);
  }
}

// Problems of the raw elements (ids, coordinates, degenerate faces), most fundamental first.
void report_element_problems(Validation& v) {
  auto& P = v.r.problems;
  if (v.bad_index)
    P.push_back({ErrorCode::kIndexOutOfRange,
                 plural(v.bad_index, "face refers", "faces refer") + " to vertices that do not exist, e.g. face " +
                     std::to_string(v.first_bad_index) + " (there are " + std::to_string(v.n) + " vertices)",
                 {{"count", v.bad_index}, {"face", v.first_bad_index}}});
  if (v.non_finite)
    P.push_back({ErrorCode::kNonFiniteCoordinate,
                 plural(v.non_finite, "vertex has", "vertices have") + " a NaN or infinite coordinate, e.g. vertex " +
                     std::to_string(v.first_non_finite),
                 {{"count", v.non_finite}, {"vertex", v.first_non_finite}}});
  if (v.repeated || v.zero_area) {
    std::string msg;
    nlohmann::json det = {{"count", v.repeated + v.zero_area}};
    if (v.repeated) {
      msg = plural(v.repeated, "face uses", "faces use") + " one vertex twice, e.g. face " + std::to_string(v.first_repeated);
      det["face"] = v.first_repeated;
      det["repeated_vertex_faces"] = v.repeated;
    }
    if (v.zero_area) {
      if (!msg.empty()) msg += "; ";
      msg += plural(v.zero_area, "face has", "faces have") + " zero area, e.g. face " + std::to_string(v.first_zero_area);
      if (!det.contains("face")) det["face"] = v.first_zero_area;
      det["zero_area_faces"] = v.zero_area;
    }
    P.push_back({ErrorCode::kDegenerateFace, msg, det});
  }
}

// Problems of the topology (edges, vertex fans, orientation, pieces, boundary), in that order.
void report_topology_problems(Validation& v) {
  const MeshReport& r = v.r;
  auto& P = v.r.problems;
  if (v.non_manifold_edges) {
    const int a = static_cast<int>(v.first_nm_key >> 32), b = static_cast<int>(v.first_nm_key & 0xFFFFFFFFu);
    P.push_back({ErrorCode::kNonManifoldEdge,
                 plural(v.non_manifold_edges, "edge is", "edges are") + " shared by more than two faces, e.g. edge " +
                     edge_name(a, b) + " by " + std::to_string(v.first_nm_count) + " faces",
                 {{"count", v.non_manifold_edges}, {"edge", {a, b}}, {"faces", v.first_nm_count}}});
  }
  if (v.non_manifold_vertices)
    P.push_back({ErrorCode::kNonManifoldVertex,
                 plural(v.non_manifold_vertices, "vertex joins", "vertices join") +
                     " separate fans of faces (faces that share only the vertex), e.g. vertex " +
                     std::to_string(v.first_nm_vertex),
                 {{"count", v.non_manifold_vertices}, {"vertex", v.first_nm_vertex}}});
  if (v.inconsistent) {
    const int a = static_cast<int>(v.first_inc_key >> 32), b = static_cast<int>(v.first_inc_key & 0xFFFFFFFFu);
    P.push_back({ErrorCode::kInconsistentOrientation,
                 plural(v.inconsistent, "edge is", "edges are") + " traversed in the same direction by both faces, e.g. edge " +
                     edge_name(a, b) + " of faces " + std::to_string(v.inc_f1) + " and " + std::to_string(v.inc_f2) +
                     (v.orientable ? " (flipping faces would fix it)" : " (the surface is not orientable)"),
                 {{"count", v.inconsistent}, {"edge", {a, b}}, {"faces", {v.inc_f1, v.inc_f2}}, {"orientable", v.orientable}}});
  }
  if (r.components > 1)
    P.push_back({ErrorCode::kMultipleComponents,
                 "the mesh has " + std::to_string(r.components) + " separate pieces; morphing needs one",
                 {{"count", r.components}}});
  if (r.boundary_edges) {
    const int a = static_cast<int>(v.first_boundary_key >> 32), b = static_cast<int>(v.first_boundary_key & 0xFFFFFFFFu);
    P.push_back({ErrorCode::kOpenBoundary,
                 "the mesh is open: " + plural(r.boundary_edges, "boundary edge", "boundary edges") + " in " +
                     plural(r.boundary_loops, "loop", "loops") + ", e.g. edge " + edge_name(a, b),
                 {{"count", r.boundary_edges}, {"loops", r.boundary_loops}, {"edge", {a, b}}}});
  }
}

}  // namespace

MeshReport validate(const MeshData& d) {
  MeshReport r;
  const size_t n = d.positions.size();
  const size_t nf_in = d.triangles.size();
  if (nf_in == 0) {
    r.unreferenced_vertices = n;
    r.problems.push_back({ErrorCode::kEmptyMesh, n == 0 ? "the mesh has no vertices and no faces" : "the mesh has no faces",
                          {{"vertices", n}}});
    return r;
  }
  if (n >= (size_t{1} << 31) || nf_in >= (size_t{1} << 31) / 3)
    throw Error(ErrorCode::kLimitExceeded, "mesh too large to validate (" + std::to_string(nf_in) + " faces)");
  Validation v(d, r);
  check_face_ids(v);
  measure_coordinates(v);
  sort_edge_uses(v);
  link_edges(v);
  find_split_vertices(v);
  check_orientable(v);
  count_components_and_loops(v);
  summarize_topology(v);
  // Problems, most fundamental first.
  report_element_problems(v);
  report_topology_problems(v);
  return r;
}

MeshReport validate(const SurfaceMesh& mesh) {
  MeshData d;
  d.positions = mesh.positions();
  d.triangles.reserve(mesh.n_faces());
  for (size_t f = 0; f < mesh.n_faces(); ++f) {
    auto v = mesh.vertices(Face(static_cast<int>(f)));
    d.triangles.push_back({v[0].idx(), v[1].idx(), v[2].idx()});
  }
  return validate(d);
}

namespace {
std::string unfit(const MeshReport& m, const char* name) {
  const std::string n(name);
  if (m.faces == 0) return n + " is empty";
  if (!m.manifold) return n + " is not a manifold surface";
  if (!m.closed) return n + " is open (" + plural(m.boundary_edges, "boundary edge", "boundary edges") + ")";
  if (m.components != 1) return n + " has " + std::to_string(m.components) + " components";
  if (!m.orientable) return n + " is not orientable";
  if (m.genus < 0) return n + " has no well-defined genus";
  return {};
}
}  // namespace

HomeomorphismCheck homeomorphic(const MeshReport& a, const MeshReport& b) {
  for (auto [m, name] : {std::pair{&a, "A"}, std::pair{&b, "B"}}) {
    std::string why = unfit(*m, name);
    if (!why.empty()) return {false, why};
  }
  if (a.genus != b.genus)
    return {false, "A has genus " + std::to_string(a.genus) + " but B has genus " + std::to_string(b.genus)};
  return {true, "both are closed, connected, orientable surfaces of genus " + std::to_string(a.genus)};
}

HomeomorphismCheck homeomorphic(const SurfaceMesh& a, const SurfaceMesh& b) { return homeomorphic(validate(a), validate(b)); }

void require_homeomorphic(const MeshReport& a, const MeshReport& b) {
  HomeomorphismCheck h = homeomorphic(a, b);
  if (!h.ok)
    throw Error(ErrorCode::kNotHomeomorphic, "the meshes cannot be morphed into each other: " + h.reason,
                {{"genus_a", a.genus}, {"genus_b", b.genus}});
}

}  // namespace polymorph
