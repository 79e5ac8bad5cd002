#pragma once
// The merged polyhedron: one closed mesh holding the connectivity of both inputs.
// Contract between overlay (producer) and morph/export/pipeline (consumers).

#include <array>
#include <cstdint>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph {

/// A point on an input mesh: a face and barycentric weights w.r.t. mesh.vertices(face).
struct SurfacePoint {
  Face face;
  Vec3 bary = Vec3::Zero();
};

/// How a merged vertex arose.
enum class MergedOrigin : std::uint8_t {
  kVertexA,        ///< a vertex of A, lying inside a face of B
  kVertexB,        ///< a vertex of B, lying inside a face of A
  kVertexAB,       ///< a vertex of A and a vertex of B at the same point
  kVertexAOnEdgeB, ///< a vertex of A on an edge of B
  kVertexBOnEdgeA, ///< a vertex of B on an edge of A
  kEdgeCrossing,   ///< an edge of A crossing an edge of B
};

struct MergedMesh {
  // per vertex
  std::vector<Vec3> pos_a, pos_b;          ///< 3D point on A and on B
  std::vector<SurfacePoint> on_a, on_b;    ///< the same as (face, barycentric) on the refined meshes
  std::vector<MergedOrigin> origin;
  std::vector<int> vertex_a, vertex_b;     ///< input vertex id when it is one, else -1
  std::vector<Vec2> uv;                    ///< position in its patch polygon (chain vertices: any side)
  std::vector<int> feature;                ///< feature index, or -1
  std::vector<int> chain;                  ///< chain index for vertices on a chain (not features), or -1
  std::vector<double> chain_t;             ///< forward arc-length parameter on that chain
  std::vector<int> patch;                  ///< patch for interior vertices, -1 on the net
  // per face
  std::vector<std::array<int, 3>> faces;   ///< counter-clockwise seen from outside
  std::vector<int> face_patch;
  std::vector<std::array<Vec2, 3>> face_uv;  ///< corner positions in the face's patch polygon
  /// Optional (empty when the producer does not fill them): the face of the refined A / B mesh
  /// that contains each merged face. Per-corner attributes (UV seams) are read through them.
  std::vector<Face> face_a, face_b;
  // per chain (optional; empty when unknown)
  std::vector<std::array<int, 2>> chain_ends;  ///< feature at chain_t = 0 and at the other end
  size_t n_vertices() const { return pos_a.size(); }
  size_t n_faces() const { return faces.size(); }
};

}  // namespace polymorph
