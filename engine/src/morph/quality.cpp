// Volume and flipped triangles along the morph (morph/quality.h).

#include "polymorph/morph/quality.h"

#include <algorithm>

#include "polymorph/core/error.h"
#include "polymorph/core/parallel.h"

namespace polymorph::morph {
namespace {

Vec3 face_normal(const std::vector<Vec3>& p, const std::array<int, 3>& f) {
  const Vec3& a = p[static_cast<size_t>(f[0])];
  return (p[static_cast<size_t>(f[1])] - a).cross(p[static_cast<size_t>(f[2])] - a);
}

double volume(const std::vector<Vec3>& p, const std::vector<std::array<int, 3>>& faces) {
  double v = 0.0;
  for (const auto& f : faces) v += p[static_cast<size_t>(f[0])].dot(p[static_cast<size_t>(f[1])].cross(p[static_cast<size_t>(f[2])]));
  return v / 6.0;
}

}  // namespace

MorphQuality measure_quality(const std::vector<std::array<int, 3>>& faces, const Trajectories& tr, const QualityOptions& opt) {
  if (opt.samples < 2) throw Error(ErrorCode::kInvalidArgument, "quality needs at least 2 samples, got " + std::to_string(opt.samples));
  for (size_t f = 0; f < faces.size(); ++f)
    for (int v : faces[f])
      if (v < 0 || static_cast<size_t>(v) >= tr.size())
        throw Error(ErrorCode::kInvalidArgument, "quality: face " + std::to_string(f) + " has vertex " + std::to_string(v) +
                                                     " of " + std::to_string(tr.size()));
  const size_t n = static_cast<size_t>(opt.samples);
  MorphQuality q;
  q.times.resize(n);
  for (size_t k = 0; k < n; ++k) q.times[k] = static_cast<double>(k) / static_cast<double>(n - 1);
  q.volume_ratio.assign(n, 1.0);
  q.flipped.assign(n, 0);
  // The ends first: their normals decide what flipped means.
  std::vector<Vec3> n0(faces.size()), n1(faces.size());
  parallel::both(
      opt.threads,
      [&] {
        const std::vector<Vec3>& p = tr.p0;
        q.volume_a = volume(p, faces);
        for (size_t f = 0; f < faces.size(); ++f) n0[f] = face_normal(p, faces[f]);
      },
      [&] {
        const std::vector<Vec3>& p = tr.p3;
        q.volume_b = volume(p, faces);
        for (size_t f = 0; f < faces.size(); ++f) n1[f] = face_normal(p, faces[f]);
      });
  std::vector<double> vol(n, 0.0);
  parallel::for_each_index(n, opt.threads, [&](size_t k) {
    const std::vector<Vec3> p = tr.positions(q.times[k]);
    vol[k] = volume(p, faces);
    size_t flipped = 0;
    for (size_t f = 0; f < faces.size(); ++f) {
      const Vec3 nt = face_normal(p, faces[f]);
      if (nt.dot(n0[f]) < 0.0 && nt.dot(n1[f]) < 0.0) ++flipped;
    }
    q.flipped[k] = flipped;
  });
  for (size_t k = 0; k < n; ++k) {
    const double t = q.times[k];
    const double expected = (1.0 - t) * q.volume_a + t * q.volume_b;
    q.volume_ratio[k] = expected != 0.0 ? vol[k] / expected : 0.0;
    if (k == 0 || q.volume_ratio[k] < q.volume_ratio_min) q.volume_ratio_min = q.volume_ratio[k], q.volume_ratio_min_t = t;
    if (q.flipped[k] > q.flipped_faces_max) q.flipped_faces_max = q.flipped[k], q.flipped_faces_max_t = t;
  }
  return q;
}

nlohmann::json to_json(const MorphQuality& q) {
  return {{"samples", q.times.size()},
          {"volume_a", q.volume_a},
          {"volume_b", q.volume_b},
          {"volume_ratio_min", q.volume_ratio_min},
          {"volume_ratio_min_t", q.volume_ratio_min_t},
          {"flipped_faces_max", q.flipped_faces_max},
          {"flipped_faces_max_t", q.flipped_faces_max_t},
          {"times", q.times},
          {"volume_ratio", q.volume_ratio},
          {"flipped_faces", q.flipped}};
}

}  // namespace polymorph::morph
