#pragma once
// A feature net embedded on one mesh: chains as simple edge paths that meet only at features.
//
// Darts: chain c traversed from its `from` feature is dart 2c, from its `to` feature dart 2c+1.
// A rotation lists, per feature, the darts leaving it in counter-clockwise order (seen from
// outside). A mesh edge outside the net that joins two net vertices is a "chord": it can block
// a later chain (no free vertex between two chains, or none in the slot a chain must leave a
// feature by). Routing searches free vertices and chord midpoints together and splits only the
// chords its path runs through, so a mesh is refined only where a chain needs the room
// (split_all_chords, the eager rule, stays available as a fallback).

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph {

using Rotation = std::vector<std::vector<int>>;  ///< per feature: darts in CCW order

inline int dart_of(int chain, bool reversed) { return 2 * chain + (reversed ? 1 : 0); }
inline int dart_chain(int dart) { return dart >> 1; }
inline bool dart_reversed(int dart) { return (dart & 1) != 0; }

/// True when `a` and `b` are the same cyclic sequence.
bool same_cyclic_order(const std::vector<int>& a, const std::vector<int>& b);

class MeshNet {
 public:
  /// Takes the mesh and its features; splits every edge that joins two features. A `cocycle`
  /// (per edge, the value of halfedge(e, 0), e.g. features::torus_cocycle) is kept up to date
  /// through every edge split, so path_class() measures homology classes on the refined mesh.
  MeshNet(SurfaceMesh mesh, std::vector<Vertex> features, std::vector<std::pair<int, int>> chain_ends,
          std::string name, std::vector<std::array<int, 2>> cocycle = {});

  const SurfaceMesh& mesh() const { return mesh_; }
  SurfaceMesh& mesh() { return mesh_; }
  SurfaceMesh release_mesh() { return std::move(mesh_); }
  const std::string& name() const { return name_; }
  const std::vector<Vertex>& features() const { return features_; }
  size_t n_chains() const { return ends_.size(); }
  std::pair<int, int> chain_ends(int c) const { return ends_[static_cast<size_t>(c)]; }
  bool routed(int c) const { return !paths_[static_cast<size_t>(c)].empty(); }
  const std::vector<Vertex>& path(int c) const { return paths_[static_cast<size_t>(c)]; }
  double path_length(int c) const;
  /// Sum of the cocycle along chain c's path (zero when no cocycle was given).
  std::array<int, 2> path_class(int c) const;
  /// Vertices the routing added by splitting edges.
  size_t added_vertices() const { return mesh_.n_vertices() - initial_vertices_; }
  /// Faces of the mesh as given, before any split.
  size_t initial_faces() const { return initial_faces_; }

  /// Routes chain c as the shortest path through free vertices. With a target rotation, the
  /// chain leaves and enters each end between the embedded chains the target puts beside it.
  /// The path may run through chords, which are then split at their midpoints. With
  /// `refine_after`, every chord along the new chain is split at once too (the eager rule).
  /// Returns false when no admissible path exists (then it changed nothing, except in a rare
  /// degenerate fan where the chords it split did not give a path: the caller refines and retries).
  bool route(int c, const Rotation* target, bool refine_after = true);
  /// Removes chain c from the mesh (its inner vertices become free again).
  void unroute(int c);
  /// Embeds a given path for chain c (vertices from its `from` feature to its `to` feature;
  /// consecutive ones adjacent, inner ones free). \throw Error kInternal when it is not valid.
  void embed(int c, const std::vector<Vertex>& path, bool refine_after = true);
  /// Splits every chord of the mesh; returns how many edges were split.
  size_t split_all_chords();
  /// Moves feature i to vertex v (v free, feature i on no routed chain).
  void move_feature(int i, Vertex v);
  /// Frees the vertex of feature i (its chains must be unrouted); the index stays, invalid.
  void remove_feature(int i);
  /// Adds a feature at a free vertex; returns its index.
  int add_feature(Vertex v);
  /// Adds a chain (unrouted); returns its index.
  int add_chain(int from, int to);
  /// Changes the ends of an unrouted chain.
  void set_chain_ends(int c, int from, int to);
  /// Splits the edge of chain c at parameter t in (0,1) of its arc length when no vertex lies
  /// there; returns the path index of the vertex at that arc length fraction.
  size_t vertex_at_arclength(int c, double fraction);

  /// CCW darts of routed chains around feature i.
  std::vector<int> rotation_at(int i) const;
  Rotation rotation() const;
  /// Chain id of the net edge e, or -1.
  int edge_chain(Edge e) const { return emark_[static_cast<size_t>(e.idx())]; }
  /// -1 free, -2 feature, else the chain whose interior holds v.
  int vertex_mark(Vertex v) const { return vmark_[static_cast<size_t>(v.idx())]; }
  /// Positions route() measures lengths with instead of the mesh's (per vertex id; null: the
  /// mesh's own). Straightening routes a chain in a 2D map of its corridor this way. While they
  /// are set, route() goes through free vertices only and splits no chord.
  void set_search_positions(const std::vector<Vec3>* p) { search_pos_ = p; }

 private:
  void grow_marks();
  Vertex split(Edge e, double t);  // split_edge that keeps the cocycle
  void split_chords_along(const std::vector<Vertex>& path);
  /// Halfedges out of `feature` outside the net in the slot the target rotation gives `dart`
  /// (all of them without a target), to free vertices; with `chords` also the chords there.
  /// `gap_chords` gets the chords facing the feature in the faces of that slot.
  std::vector<Halfedge> allowed_out(int feature, int dart, const Rotation* target, bool chords = false,
                                    std::vector<Edge>* gap_chords = nullptr) const;
  int dart_at(Vertex v, Halfedge h) const;  // dart of the net edge of h leaving feature vertex v
  struct RouteSearch;  // route()'s A* query (routing.cpp)
  /// Sizes the A* scratch for `nodes` nodes and returns the new query's stamp.
  unsigned begin_query(size_t nodes);
  /// Embeds chain c along the path route() found from s to g (parent_), splitting the chords
  /// it runs through; false in a degenerate fan where the splits do not give a path.
  bool embed_found(int c, Vertex s, Vertex g, bool refine_after);

  SurfaceMesh mesh_;
  std::vector<Vertex> features_;
  std::vector<std::pair<int, int>> ends_;
  std::vector<std::vector<Vertex>> paths_;
  std::vector<int> vmark_, emark_;
  std::string name_;
  std::vector<std::array<int, 2>> cocycle_;
  size_t initial_vertices_ = 0;
  size_t initial_faces_ = 0;
  // A* scratch, stamped per query.
  std::vector<double> dist_;
  std::vector<int> parent_;
  std::vector<unsigned> stamp_, closed_, goal_;
  unsigned query_ = 0;
  const std::vector<Vec3>* search_pos_ = nullptr;
};

}  // namespace polymorph
