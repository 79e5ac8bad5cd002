#pragma once
// How well a morph keeps its shape, measured on every run (stats "quality"): the enclosed volume
// along the morph against the straight blend of A's and B's volumes, and the triangles that turn
// over (their normal at t points against both their normal at t = 0 and at t = 1), by count and
// by their share of the area. Two things count as turned over besides real folds: slivers of the
// overlay (a triangle thin at one end turns over at the least sideways motion; they carry almost
// no area) and a part that turns by more than half a circle (halfway, a rigid triangle turned by
// 200 degrees points away from both ends).
// O(samples x (vertices + faces)); the samples run in parallel.

#include <array>
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/morph/trajectory.h"

namespace polymorph::morph {

struct QualityOptions {
  int samples = 17;  ///< times k / (samples - 1), k = 0..samples-1 (>= 2)
  int threads = 1;   ///< thread budget over the samples
};

struct MorphQuality {
  std::vector<double> times;
  std::vector<double> volume_ratio;  ///< volume(t) / ((1 - t) volume(A) + t volume(B)) per sample
  std::vector<size_t> flipped;       ///< faces flipped at each sample
  std::vector<double> flipped_area;  ///< the flipped faces' share of the surface's area at each sample
  double volume_a = 0.0, volume_b = 0.0;
  double volume_ratio_min = 1.0, volume_ratio_min_t = 0.0;
  size_t flipped_faces_max = 0;
  double flipped_faces_max_t = 0.0;
  double flipped_area_max = 0.0;
};

/// The measures of `trajectories` over the triangles `faces` (counter-clockwise from outside).
MorphQuality measure_quality(const std::vector<std::array<int, 3>>& faces, const Trajectories& trajectories,
                             const QualityOptions& opt = {});

/// Vertex positions at a morph time in [0, 1] (called from several threads at once).
using PositionsAt = std::function<std::vector<Vec3>(double time)>;

/// The same measures of any morph (key shapes): `at_a` and `at_b` are its ends.
MorphQuality measure_quality(const std::vector<std::array<int, 3>>& faces, const std::vector<Vec3>& at_a,
                             const std::vector<Vec3>& at_b, const PositionsAt& positions, const QualityOptions& opt = {});

/// {"samples", "volume_a", "volume_b", "volume_ratio_min", "volume_ratio_min_t", "flipped_faces_max",
///  "flipped_faces_max_t", "flipped_area_max", "times": [...], "volume_ratio": [...],
///  "flipped_faces": [...], "flipped_area": [...]}
nlohmann::json to_json(const MorphQuality& q);

}  // namespace polymorph::morph
