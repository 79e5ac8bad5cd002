#pragma once
// glTF 2.0 binary (.glb) output of a morph that any glTF viewer plays.
//
// Bezier mode (every vertex shares one time window): the base mesh holds the positions on A,
// three morph targets hold P1-P0, P2-P0, P3-P0, and an animation drives their weights with
// the Bernstein values 3(1-t)^2 t, 3(1-t) t^2, t^3 of t = easing(time), so each sample time shows
// the exact Bezier positions. Key-shape mode (per-feature timing differs, or asked for): K shapes
// sampled at times k / (K-1) become K-1 targets, played with LINEAR weights; solved key shapes
// (morph/keyframes.h, arap interpolation) are written the same way.
// Normals, colors and UVs blend linearly in t through the same targets (Bernstein's linear
// precision: sum_k (k/3) b_k(t) = t). Two different textures give two primitives: A opaque, and
// B blended on top with a vertex alpha that goes 0 -> 1 (a cross-fade).

#include <array>
#include <string>
#include <vector>

#include "polymorph/mesh/surface_mesh.h"
#include "polymorph/morph/attributes.h"
#include "polymorph/morph/keyframes.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/overlay/merged_mesh.h"

namespace polymorph::exporter {

/// An image to embed as a base color texture.
struct TextureImage {
  std::string bytes;      ///< encoded file (PNG or JPEG)
  std::string mime_type;  ///< "image/png" or "image/jpeg"
  bool empty() const { return bytes.empty(); }
};

struct MorphGlbOptions {
  int samples = 61;              ///< animation samples of the Bezier weights (exact at each)
  int keyframes = 0;             ///< > 0: always K sampled key shapes; 0: automatic
  int fallback_keyframes = 16;   ///< K when timing differs per vertex and `keyframes` is 0
  /// Solved key shapes (arap interpolation): the K - 1 targets are these, normals turned by each
  /// vertex's rotation; `keyframes` and the trajectories' inner control points are then unused.
  const morph::Keyframes* keyframes_solved = nullptr;
  double duration = 2.0;         ///< seconds from A to B
  bool normals = true;           ///< write NORMAL (and per-target normal deltas)
  const morph::MorphAttributes* attributes = nullptr;  ///< carried attributes; null: computed normals only
  TextureImage texture_a{}, texture_b{};  ///< base color images (used when the attributes have UVs)
  std::string name = "polymorph";
  int threads = 2;  ///< thread budget above 50k merged vertices (normals of A and B, buffer writes); bytes do not depend on it
};

/// What write_morph_glb chose.
struct MorphGlbInfo {
  bool bezier = true;  ///< three Bezier targets (else key shapes)
  int targets = 0;
  int primitives = 1;
  size_t vertices = 0;  ///< output vertices (merged vertices split at attribute seams)
};

/// The morph as .glb bytes. \throw Error kExportFailed / kInvalidArgument for inconsistent input.
std::string write_morph_glb(const MergedMesh& mesh, const morph::Trajectories& trajectories,
                            const MorphGlbOptions& opt = {}, MorphGlbInfo* info = nullptr);
/// Straight-line morph (linear timing).
std::string write_morph_glb(const MergedMesh& mesh, const MorphGlbOptions& opt = {});

/// A static triangle mesh as .glb (one frame), with area-weighted vertex normals.
std::string write_static_glb(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces,
                             const std::string& name = "frame");
/// A static triangle mesh as Wavefront OBJ text.
std::string write_obj(const std::vector<Vec3>& positions, const std::vector<std::array<int, 3>>& faces);

}  // namespace polymorph::exporter
