#pragma once
// The result of routing a feature net on both meshes and cutting them into patches.
// This is the contract between features/decompose (producer) and param/overlay (consumers).

#include <string>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph {

/// One chain of the net: a simple edge path between two features on each mesh.
struct Chain {
  int from = -1, to = -1;          ///< feature indices at its ends
  std::vector<Vertex> path_a;      ///< vertices of mesh_a from feature `from` to feature `to`
  std::vector<Vertex> path_b;      ///< same on mesh_b
  bool added = false;              ///< true when net completion added it (not drawn by the person)
};

/// A side of a patch boundary: a chain traversed forward or reversed.
struct PatchSide {
  int chain = -1;
  bool reversed = false;  ///< true when the patch boundary runs from chain.to to chain.from
};

/// A morphing patch: a topological disk on each mesh bounded by the same cycle of chains.
/// The boundary runs counter-clockwise seen from outside (the patch is on the left).
struct Patch {
  std::vector<PatchSide> sides;    ///< boundary cycle of chains
  std::vector<Face> faces_a;       ///< faces of mesh_a inside the patch
  std::vector<Face> faces_b;
};

/// Both (possibly refined) meshes, the routed net and the patches.
struct Decomposition {
  SurfaceMesh mesh_a, mesh_b;      ///< input meshes after local refinement by routing
  std::vector<Vertex> feature_a;   ///< feature i is vertex feature_a[i] on mesh_a
  std::vector<Vertex> feature_b;
  std::vector<Chain> chains;
  std::vector<Patch> patches;
  std::vector<int> face_patch_a;   ///< patch id of every face of mesh_a
  std::vector<int> face_patch_b;
  int genus = 0;
  /// Per feature, the darts of its chains in counter-clockwise order (same on both meshes):
  /// dart 2c leaves along chain c from its `from` end, dart 2c+1 from its `to` end.
  std::vector<std::vector<int>> rotation;
  std::vector<std::string> warnings;  ///< e.g. features that sit mirror-wise on B
  size_t added_vertices_a = 0;        ///< vertices routing added to mesh_a by splitting edges
  size_t added_vertices_b = 0;
  size_t input_faces_a = 0;           ///< faces of the input meshes, before any refinement
  size_t input_faces_b = 0;           ///< (0: not known; mesh_a / mesh_b are counted instead)
};

/// Faces of A plus faces of B as given (the refined meshes' when those counts are not known):
/// what the merged size is measured against.
inline size_t input_face_count(const Decomposition& d) {
  return d.input_faces_a > 0 && d.input_faces_b > 0 ? d.input_faces_a + d.input_faces_b
                                                    : d.mesh_a.n_faces() + d.mesh_b.n_faces();
}

}  // namespace polymorph
