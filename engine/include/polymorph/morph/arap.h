#pragma once
// As-rigid-as-possible shape interpolation over the merged polyhedron (`--interpolation arap`).
// Every merged triangle has a shape on A and on B with one connectivity, so the affine map J from
// its A shape to its B shape is known (the triangle's normal, scaled by 1 / sqrt of its length,
// as a third column makes J a 3 x 3 map). J = R S (polar decomposition: rotation times symmetric
// stretch); at parameter t the triangle's wanted map is
//   J(t) = Rot(t r_pose) Rot(t r_f) ((1 - t) I + t S),
// where r_pose is the rotation of the feature pose (morph/interpolation.h; zero without one) and
// r_f the rotation vector of Rot(r_pose)^T R, taken on the branch closest to its neighbours' (a
// breadth-first walk over the faces, so a region that turns by nearly pi turns one way as a whole
// and no triangle takes the long way round). Positions at each key time come from one sparse
// least-squares problem over the triangles' edges,
//   min  sum_f sum_{edges ij of f} w_f |x_j - x_i - J_f(t_f) (a_j - a_i)|^2,
// solved for the shape alone (one vertex pinned, then placed so its centroid follows the straight
// blend's). Features whose trajectory has a user tangent are then held on that shape's path plus
// the tangent's offset from the straight line, and the rest solved again, so the feature file's
// tangents steer the morph without forcing the features onto a path the shape does not take.
// Each matrix does not depend on t, so it is factored once (sparse Cholesky) and every key, and
// every trajectory edit later, is triangular solves. t_f is the mean trajectory parameter of the
// face's vertices at the key's time, so per-feature timing windows and easing steer the regions
// they weigh on.

#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/morph/interpolation.h"
#include "polymorph/morph/keyframes.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/overlay/merged_mesh.h"

namespace polymorph::morph {

/// What the set-up found and what the solves cost.
struct ArapStats {
  size_t vertices = 0, faces = 0, held = 0;
  size_t degenerate_faces = 0;  ///< zero area on A: their map is the pose's (tiny weight)
  size_t reflected_faces = 0;   ///< det J < 0 (the triangle turns over between A and B)
  double max_local_angle_deg = 0.0;  ///< largest |r_f| after the branch walk
  double setup_ms = 0.0, factor_ms = 0.0;
  double solve_ms_per_key = 0.0;  ///< mean over the inner keys of the last solve()
  int keys_solved = 0;
  bool tangent_solves = false;  ///< a second solve per key held the features with tangents
};

class ArapInterpolator {
 public:
  /// Precomputes the per-face maps and factors the shape's system. `held` lists the merged
  /// vertices held when their trajectories carry tangents (entries < 0 skipped). \throw Error kInvalidArgument for an empty mesh or a held vertex out of
  /// range; kInternal when the factorization fails (a mesh in pieces without a held vertex).
  ArapInterpolator(const MergedMesh& mesh, const std::vector<int>& held, const RigidPose& pose, int threads = 1);
  ~ArapInterpolator();
  ArapInterpolator(const ArapInterpolator&) = delete;
  ArapInterpolator& operator=(const ArapInterpolator&) = delete;

  /// K >= 2 keys at morph times k / (K - 1): key 0 is pos_a and key K-1 pos_b exactly; `paths`
  /// give each vertex's parameter at a time (windows, easing) and the held vertices' tangent
  /// offsets. The same mesh as the constructor's. \throw Error kInvalidArgument (K < 2, sizes differ).
  Keyframes solve(const MergedMesh& mesh, const Trajectories& paths, int keys) const;

  const ArapStats& stats() const;
  /// Per face: r_f, the rotation vector relative to the pose after the branch walk.
  const std::vector<Vec3>& local_rotations() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// {"vertices", "faces", "held", "degenerate_faces", "reflected_faces", "max_local_angle_deg",
///  "keys", "tangent_solves", "ms": {"setup", "factor", "solve_per_key"}}
nlohmann::json to_json(const ArapStats& s);

}  // namespace polymorph::morph
