#pragma once
// A feature net on two meshes that can be routed, decomposed and edited locally.
//
// decompose() is NetSession(a, b, spec, options).route_all() + decomposition(). The edits
// (paper, section 7) change the net and re-route only the chains they touch; decomposition()
// then recomputes only the patches whose chain cycle changed.

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "polymorph/decompose/decomposition.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/features/net_graph.h"
#include "polymorph/features/routing.h"

namespace polymorph {

class NetSession {
 public:
  /// Resolves the features on both meshes and checks the net's shape (every feature on at
  /// least two chains, equal genus). \throw Error kInvalidFeatures, kNotHomeomorphic.
  NetSession(const SurfaceMesh& a, const SurfaceMesh& b, const FeatureSpec& spec, const NetOptions& options);

  /// Embeds chain c along given paths (vertices of the meshes the session was made with, from its
  /// `from` feature to its `to` feature) before route_all(), which then keeps them.
  /// \throw Error kInternal when a path is not a free simple path between the chain's features.
  void fix_chain(int c, const std::vector<Vertex>& path_a, const std::vector<Vertex>& path_b);
  /// The rotation route_all() imposes on both meshes (over all chains), instead of one it derives;
  /// `source` is reported by rotation_source().
  void set_target_rotation(Rotation rot, std::string source);

  /// Routes every chain on both meshes. \throw Error kRoutingFailed, kInconsistentNet, kCanceled.
  void route_all();
  /// Patches of the routed net. \throw Error kInconsistentNet, kPatchNotDisk.
  Decomposition decomposition();

  // --- local edits (after route_all) ---
  /// Adds and routes a chain between two features; returns its id.
  int add_chain(int from, int to);
  /// Removes chain c (ids of the others stay; removed chains are dropped from decomposition()).
  void remove_chain(int c);
  /// Splits chain c at vertex v of mesh `side` ('a' or 'b'), which must be an inner vertex of
  /// the chain there; on the other mesh the new feature sits at the same relative arc length
  /// (splitting an edge when needed). Returns the new feature; the halves are chain c (from
  /// its `from` end to the new feature) and a new chain (to its `to` end).
  int split_chain(int c, char side, Vertex v);
  /// Moves feature i on mesh `side` to vertex v and re-routes its chains.
  void move_feature(int i, char side, Vertex v);
  /// Deletes feature i and its chains (feature ids of the others stay).
  void delete_feature(int i);

  /// The current net as a feature file over the current (refined) meshes: features by vertex
  /// id, live chains in id order, deleted features left out.
  FeatureSpec current_spec() const;

  const MeshNet& net_a() const { return *a_; }
  const MeshNet& net_b() const { return *b_; }
  const std::vector<std::string>& warnings() const { return warnings_; }
  /// How many patches the last decomposition() reused from the one before.
  size_t reused_patches() const { return reused_; }
  /// Which routing produced the rotation: "planar_embedding", "geometry_of_a", "routed_on_a",
  /// or "sequential".
  const std::string& rotation_source() const { return rotation_source_; }

 private:
  struct CachedPatch {
    std::vector<int> chains, versions;  // chain ids of the cycle and their versions when cached
    std::vector<Face> faces_a, faces_b;
  };
  NetGraph graph() const;  // all chains (removed ones too), for dart bookkeeping
  NetGraph live_graph(std::vector<int>* chain_ids = nullptr) const;  // live chains only
  bool spec_chain_touches(size_t c, int f) const;
  void check_shape() const;
  void compute_geometry();
  std::vector<int> routing_order() const;
  void route_chain(int c, const Rotation* target_a, const Rotation* target_b);
  void route_on(MeshNet& net, int c, const Rotation* target);
  /// Re-routes chain c on `net` along the straight line of its corridor's map.
  void straighten_on(MeshNet& net, int c);
  /// straighten_on() of every chain in `order`, A's and B's nets on two threads unless
  /// NetOptions::threads is 1.
  void straighten_all(const std::vector<int>& order);
  void check_rotations() const;
  void mirror_warning();
  // decomposition()'s steps, over its work (defined in net_session.cpp).
  struct PatchFaces;
  void check_patch_cycles(const PatchFaces& w) const;  // no chain or feature twice on a patch
  void reuse_cached_patches(PatchFaces& w);
  /// Flood-fills the patches not reused on mesh s (0 = A); false when a reused patch was
  /// refined since it was cached (some faces are in no patch), so all must be redone.
  bool flood_patches(PatchFaces& w, int s) const;
  [[noreturn]] void throw_merged_patches(const PatchFaces& w, int s, size_t p, int clash) const;
  void check_patch_disks(const PatchFaces& w, int s) const;  // each patch has Euler characteristic 1
  void update_cache(const PatchFaces& w);
  Decomposition assemble(PatchFaces& w, const std::vector<int>& ids) const;
  std::string chain_name(int c) const;
  std::string order_text(const std::vector<int>& darts) const;
  std::vector<Vec3> vertex_normals_near(const SurfaceMesh& m, const std::vector<Vertex>& vs) const;
  void throw_if_canceled() const;
  std::vector<int> chains_at(int feature) const;  // live chains ending at the feature
  void check_feature(int i, const char* what) const;
  void after_edit();

  NetOptions options_;
  FeatureSpec spec_;
  int genus_ = 0;
  std::unique_ptr<MeshNet> a_, b_;
  std::vector<char> chain_alive_, feature_alive_;
  std::vector<std::string> origin_;
  // Geometry of the unrefined inputs: rotation of straight estimates, and estimated lengths.
  Rotation geo_a_, geo_b_;
  /// Per feature: its chains' chord directions are well apart in the tangent plane.
  std::vector<char> geo_clear_a_, geo_clear_b_;
  std::vector<double> est_len_;
  Rotation target_;
  bool have_target_ = false;
  Rotation hint_rotation_;
  std::string hint_source_;
  bool have_hint_ = false;
  std::string rotation_source_;
  std::vector<std::string> warnings_;
  // Cache of patches by their chain cycle (as dart list), for local recomputation.
  std::map<std::vector<int>, CachedPatch> cache_;
  std::vector<int> chain_version_;  // bumped whenever a chain's path changes
  size_t reused_ = 0;
};

}  // namespace polymorph
