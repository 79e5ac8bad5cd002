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

// Enclosed volume (sum of signed tetrahedra a . (b x c) / 6) and, in the same pass over the faces,
// each face's normal (into `normals`) or, given the end normals, how many faces point against both.
struct Pass {
  double volume = 0.0;
  size_t flipped = 0;
  double area = 0.0, flipped_area = 0.0;
};

Pass measure(const std::vector<Vec3>& p, const std::vector<std::array<int, 3>>& faces, std::vector<Vec3>* normals,
             const std::vector<Vec3>* n0, const std::vector<Vec3>* n1) {
  Pass out;
  for (size_t f = 0; f < faces.size(); ++f) {
    const Vec3& a = p[static_cast<size_t>(faces[f][0])];
    out.volume += a.dot(p[static_cast<size_t>(faces[f][1])].cross(p[static_cast<size_t>(faces[f][2])]));
    const Vec3 nt = face_normal(p, faces[f]);
    if (normals) (*normals)[f] = nt;
    const double area = 0.5 * nt.norm();
    out.area += area;
    if (n0 && nt.dot((*n0)[f]) < 0.0 && nt.dot((*n1)[f]) < 0.0) ++out.flipped, out.flipped_area += area;
  }
  out.volume /= 6.0;
  return out;
}

}  // namespace

MorphQuality measure_quality(const std::vector<std::array<int, 3>>& faces, const Trajectories& tr, const QualityOptions& opt) {
  return measure_quality(faces, tr.p0, tr.p3, [&tr](double t) { return tr.positions(t); }, opt);
}

MorphQuality measure_quality(const std::vector<std::array<int, 3>>& faces, const std::vector<Vec3>& at_a,
                             const std::vector<Vec3>& at_b, const PositionsAt& positions, const QualityOptions& opt) {
  if (at_a.size() != at_b.size())
    throw Error(ErrorCode::kInvalidArgument, "quality: " + std::to_string(at_a.size()) + " positions at A, " +
                                                 std::to_string(at_b.size()) + " at B");
  if (opt.samples < 2) throw Error(ErrorCode::kInvalidArgument, "quality needs at least 2 samples, got " + std::to_string(opt.samples));
  for (size_t f = 0; f < faces.size(); ++f)
    for (int v : faces[f])
      if (v < 0 || static_cast<size_t>(v) >= at_a.size())
        throw Error(ErrorCode::kInvalidArgument, "quality: face " + std::to_string(f) + " has vertex " + std::to_string(v) +
                                                     " of " + std::to_string(at_a.size()));
  const size_t n = static_cast<size_t>(opt.samples);
  MorphQuality q;
  q.times.resize(n);
  for (size_t k = 0; k < n; ++k) q.times[k] = static_cast<double>(k) / static_cast<double>(n - 1);
  q.volume_ratio.assign(n, 1.0);
  q.flipped.assign(n, 0);
  q.flipped_area.assign(n, 0.0);
  // The ends first: their normals decide what flipped means. At t = 0 and t = 1 the positions are
  // the ends themselves (ratio 1, nothing flipped), so only the inner samples are evaluated.
  std::vector<Vec3> n0(faces.size()), n1(faces.size());
  parallel::both(
      opt.threads, [&] { q.volume_a = measure(at_a, faces, &n0, nullptr, nullptr).volume; },
      [&] { q.volume_b = measure(at_b, faces, &n1, nullptr, nullptr).volume; });
  std::vector<double> vol(n, 0.0);
  vol.front() = q.volume_a;
  vol.back() = q.volume_b;
  parallel::for_each_index(n - 2, opt.threads, [&](size_t i) {
    const size_t k = i + 1;
    const Pass pass = measure(positions(q.times[k]), faces, nullptr, &n0, &n1);
    vol[k] = pass.volume;
    q.flipped[k] = pass.flipped;
    q.flipped_area[k] = pass.area > 0.0 ? pass.flipped_area / pass.area : 0.0;
  });
  for (size_t k = 0; k < n; ++k) {
    const double t = q.times[k];
    const double expected = (1.0 - t) * q.volume_a + t * q.volume_b;
    q.volume_ratio[k] = expected != 0.0 ? vol[k] / expected : 0.0;
    if (k == 0 || q.volume_ratio[k] < q.volume_ratio_min) q.volume_ratio_min = q.volume_ratio[k], q.volume_ratio_min_t = t;
    if (q.flipped[k] > q.flipped_faces_max) q.flipped_faces_max = q.flipped[k], q.flipped_faces_max_t = t;
    q.flipped_area_max = std::max(q.flipped_area_max, q.flipped_area[k]);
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
          {"flipped_area_max", q.flipped_area_max},
          {"times", q.times},
          {"volume_ratio", q.volume_ratio},
          {"flipped_faces", q.flipped},
          {"flipped_area", q.flipped_area}};
}

}  // namespace polymorph::morph
