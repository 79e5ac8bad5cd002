#pragma once
// A morph given as key shapes instead of one Bezier per vertex (what `arap` interpolation makes,
// morph/arap.h): K positions of every merged vertex at the morph times k / (K - 1), played
// piecewise linearly between them. Timing windows and easing are already in the keys. Each vertex
// also has the rotation vector that carries its frame from A to B, so normals turn with the
// surface instead of passing through zero on the straight blend:
//   n(t) = normalize((1 - t) Rot(t r) n_A + t Rot((t - 1) r) n_B).
// Layout in the stream: proto/stream-frames.md, format 3.

#include <vector>

#include <Eigen/Core>

#include "polymorph/mesh/surface_mesh.h"

namespace polymorph::morph {

struct Keyframes {
  /// K >= 2 shapes of #V points; keys.front() is the shape on A and keys.back() the one on B.
  /// Stored as float32 (what every output holds; 12 bytes per vertex and key).
  std::vector<std::vector<Eigen::Vector3f>> keys;
  std::vector<Vec3> rotation;  ///< per vertex: axis times angle (radians, may exceed pi) from A to B

  int count() const { return static_cast<int>(keys.size()); }
  size_t n_vertices() const { return keys.empty() ? 0 : keys.front().size(); }
  double time(int k) const { return count() > 1 ? static_cast<double>(k) / (count() - 1) : 0.0; }
  /// The key interval holding `time` (clamped to [0, 1]) and the blend u in it.
  void locate(double time, int& k, double& u) const;
  Vec3 position(size_t v, double time) const;
  std::vector<Vec3> positions(double time) const;
};

/// Rot(v): the rotation by |v| radians about v / |v| (the identity for v = 0).
Eigen::Matrix3d rotation_of(const Vec3& v);

/// The normal at morph time t from the normals at the ends and the vertex's rotation vector.
Vec3 keyframe_normal(const Vec3& normal_a, const Vec3& normal_b, const Vec3& rotation, double t);

}  // namespace polymorph::morph
