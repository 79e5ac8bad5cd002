#pragma once
// Private to the planar overlay (engine/src/overlay/planar_overlay*.cpp, edge_tracing.cpp): the
// input triangulations with their tables, the locations and traces of the edge walks, the
// directed edge pieces, and the cell triangulation. See overlay.h for the method.

#include <array>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "polymorph/overlay/overlay.h"

namespace polymorph::overlay::detail {

// Where a point lies in a triangulation: on a vertex, inside an edge, inside a face; kCross is a
// proper crossing of the traced segment with an edge.
struct Loc {
  enum Kind : std::uint8_t { kNone, kVertex, kEdge, kFace, kCross };
  Kind kind = kNone;
  int id = -1;
  bool operator==(const Loc&) const = default;
};

// What a traced segment runs through between two consecutive points: a face, or along an edge
// (collinear overlap) walked from vertex `from`.
struct Medium {
  int face = -1;
  int edge = -1;
  int from = -1;
};

struct Trace {
  int edge = -1;  // traced edge of the other triangulation
  int from = -1;  // its first vertex
  std::vector<Loc> pts;
  std::vector<Medium> med;  // med[j] lies between pts[j] and pts[j + 1]
};

// All traces of one triangulation, stored flat: trace i has points pts[pts_off[i] ..
// pts_off[i + 1]) and media med[med_off[i] .. med_off[i + 1]).
struct Traces {
  std::vector<int> edge, from;
  std::vector<size_t> pts_off{0}, med_off{0};
  std::vector<Loc> pts;
  std::vector<Medium> med;
  size_t size() const { return edge.size(); }
  void append(const Trace& t) {
    edge.push_back(t.edge);
    from.push_back(t.from);
    pts.insert(pts.end(), t.pts.begin(), t.pts.end());
    med.insert(med.end(), t.med.begin(), t.med.end());
    pts_off.push_back(pts.size());
    med_off.push_back(med.size());
  }
};

inline std::uint64_t pair_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

// One input triangulation with edge and incidence tables.
struct Tri2 {
  std::string name;  // "patch 3 mesh A" for messages
  int n_vertices = 0;
  int n_sides = 0;
  std::vector<Vec2> uv;
  std::vector<std::array<int, 3>> tri;
  std::vector<std::array<int, 2>> ev;  // edge endpoints
  std::vector<std::array<int, 2>> ef;  // face left of ev[0]->ev[1], face right (-1: outside)
  std::vector<std::array<int, 3>> te;  // edge from corner k to corner k+1
  std::vector<int> vt_off, vt;         // incident triangles per vertex
  std::vector<int> ve_off, ve;         // incident edges per vertex
  std::vector<int> side;               // polygon side per boundary vertex (corner: the side it starts), else -1
  std::vector<double> s;               // position along that side, [0, 1)
  std::vector<double> t;               // chain parameter
  std::vector<char> corner;
  std::unordered_map<std::uint64_t, int> edge_of;

  int edge(int u, int w) const {
    auto it = edge_of.find(pair_key(u, w));
    return it == edge_of.end() ? -1 : it->second;
  }
  bool boundary_edge(int e) const { return ef[static_cast<size_t>(e)][1] < 0; }
  int left(int e, int from) const {
    const auto& E = ev[static_cast<size_t>(e)];
    return E[0] == from ? ef[static_cast<size_t>(e)][0] : ef[static_cast<size_t>(e)][1];
  }
  int right(int e, int from) const {
    const auto& E = ev[static_cast<size_t>(e)];
    return E[0] == from ? ef[static_cast<size_t>(e)][1] : ef[static_cast<size_t>(e)][0];
  }
  int other(int e, int v) const {
    const auto& E = ev[static_cast<size_t>(e)];
    return E[0] == v ? E[1] : E[0];
  }
  const Vec2& p(int v) const { return uv[static_cast<size_t>(v)]; }
};

[[noreturn]] void fail(const std::string& msg);

// planar_overlay_input.cpp: the triangulation of one mesh's half of `map` (`which`: "A" or
// "B"), validated, with its border vertices snapped onto their polygon sides and its interior
// points onto the 2^-snap_bits grid.
Tri2 build_tri(const PatchMap& map, const MappedPatchSide& side, const char* which, int snap_bits);
// Fails unless every triangle of T is counter-clockwise with nonzero area.
void check_triangles(const Tri2& T);

// edge_tracing.cpp: locates every vertex of S in T and traces every interior edge of S through
// T. On entry loc[v] holds the (symbolic) location of each boundary vertex of S; on return, of
// every vertex. `steps` counts faces and vertices visited.
Traces trace_all(const Tri2& S, const Tri2& T, std::vector<Loc>& loc, long& steps);

// Supporting line of an edge piece: an A edge, a B edge or a polygon side.
struct Line {
  std::uint8_t type = 0;  // 0: A edge, 1: B edge, 2: polygon side
  int id = -1;
};

struct HalfPiece {
  int from = -1, to = -1;
  int fa = -1, fb = -1;  // the cell on its left
  Line line;
};

// planar_overlay_triangulation.cpp: groups the directed pieces by the cell on their left (an A
// triangle x B triangle), chains each group into the cell's boundary cycle and triangulates the
// cell into out.triangles / triangle_a / triangle_b (out.vertices must be complete).
// `where` names the patch for messages.
void triangulate_cells(const std::vector<HalfPiece>& pieces, const Tri2& A, const Tri2& B, const std::string& where,
                       PlanarOverlay& out);

}  // namespace polymorph::overlay::detail
