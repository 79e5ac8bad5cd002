#pragma once
// Draco stream of a morph: one Draco mesh per patch carrying, per vertex, the positions on A and
// on B, both inner Bezier control points and the time window (and normals, UVs, colors of A and B
// when given), so a client evaluates the morph on the GPU. Layout: proto/stream-frames.md,
// section "Draco patch payload".
//
// Every attribute carries Draco attribute metadata {"name": ...}; the geometry metadata records
// the patch id, the format version and the quantization, so the payload describes itself.

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/morph/attributes.h"
#include "polymorph/morph/keyframes.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/overlay/merged_mesh.h"

namespace polymorph::exporter {

struct DracoPatchOptions {
  /// One absolute quantization step for the whole morph: position_bits over the largest side of
  /// the merged mesh's box (at A or at B, whichever is larger). Each patch's position_a and
  /// position_b get the fewest bits whose step over the patch's own box is at most that; the control
  /// point offsets likewise.
  int position_bits = 12;   ///< 1/4095 of the morph's size (Draco's and gltf-pipeline's own default is 11)
  /// > 0: the morph's size for that step (largest side of the merged box at A or at B), for
  /// payloads of a partial merged mesh (the server's live stream) that must use the final step;
  /// 0: taken from the trajectories' p0 and p3.
  double position_range = 0.0;
  int timing_bits = 10;     ///< timing (start, end): step 1/(2^bits - 1) of the duration, fewest bits over the payload's range
  int normal_bits = 10;     ///< normal_a, normal_b (octahedral)
  int uv_bits = 12;         ///< uv_a, uv_b
  int color_bits = 8;       ///< color_a, color_b
  bool vertex_ids = true;   ///< add "vertex_id" (merged vertex index, exact) for edits and seams
  int encoding_speed = 0;   ///< Draco speed 0 (smallest) .. 10 (fastest)
  int decoding_speed = 0;
  /// encode_draco_patches: > 0 joins consecutive patches into one payload while it holds at most
  /// this many points (a patch bigger than that stays alone), saving Draco's per-mesh overhead
  /// on small patches; 0: one payload per patch.
  size_t batch_points = 0;
  /// Solved key shapes (arap interpolation): payloads of format 3 (position_a, position_b,
  /// key_offsets, rotation; no control offsets or timing). Null: format 2 from the trajectories.
  const morph::Keyframes* keyframes = nullptr;
  /// encode_draco_patches: payloads encoded at once on up to this many threads (same bytes)
  int threads = 1;
};

/// One encoded patch.
struct DracoPatch {
  int patch = -1;             ///< the (first) patch
  std::vector<int> patches;   ///< every patch in the payload (batched: several, with "patch_id")
  std::string bytes;          ///< the Draco buffer (the frame payload)
  size_t vertices = 0, faces = 0;
  size_t raw_bytes = 0;       ///< the same data as float32 attributes + uint32 indices
  nlohmann::json header;      ///< {"patch", "patches", "format", "vertices", "faces", "attributes": {name: unique id}, "quantization": {name: bits}}
};

/// The batching rule of encode_draco_patches, fed one finished patch at a time (in patch order), so
/// a live stream forms the same batches: a patch whose points would push the pending batch over
/// batch_points closes it first; a batch that reaches batch_points closes at once (a patch bigger
/// than that leaves alone as soon as it is added); batch_points 0 closes every patch alone.
class DracoBatcher {
 public:
  explicit DracoBatcher(size_t batch_points) : batch_points_(batch_points) {}
  /// Adds a finished patch with `points` points; returns the batches that closed (0, 1 or 2).
  std::vector<std::vector<int>> add(int patch, size_t points);
  /// The pending batch (empty when none), which is then closed.
  std::vector<int> finish();
  size_t pending_points() const { return pending_points_; }

 private:
  size_t batch_points_;
  std::vector<int> pending_;
  size_t pending_points_ = 0;
};

/// Points a patch's payload has: the distinct merged vertices of the faces with face_patch == patch
/// (what DracoBatcher counts; a chain vertex counts once in each patch beside it).
size_t draco_patch_points(const MergedMesh& mesh, int patch);

/// Encodes the faces with face_patch == patch. \throw Error kInvalidArgument (no such patch,
/// inconsistent sizes), kExportFailed (Draco refused).
DracoPatch encode_draco_patch(const MergedMesh& mesh, const morph::Trajectories& trajectories, int patch,
                              const DracoPatchOptions& opt = {}, const morph::MorphAttributes* attributes = nullptr);
/// One payload of several patches (a batch, with "patch_id"; one patch: as encode_draco_patch).
/// \throw Error kInvalidArgument (empty list, a patch without faces), kExportFailed.
DracoPatch encode_draco_batch(const MergedMesh& mesh, const morph::Trajectories& trajectories, const std::vector<int>& patches,
                              const DracoPatchOptions& opt = {}, const morph::MorphAttributes* attributes = nullptr);
/// Every patch, in patch order (patches without faces are skipped), batched by opt.batch_points
/// with DracoBatcher over draco_patch_points.
std::vector<DracoPatch> encode_draco_patches(const MergedMesh& mesh, const morph::Trajectories& trajectories,
                                             const DracoPatchOptions& opt = {},
                                             const morph::MorphAttributes* attributes = nullptr);

/// The WebSocket binary frame of one patch (24-byte "PMPF" envelope of proto/stream-frames.md).
std::string stream_frame(const DracoPatch& patch, std::uint32_t patches_total, std::uint32_t revision = 0);
/// result.drc: every payload's frame back to back (patches_total counts patches, not frames).
std::string stream_frames(const std::vector<DracoPatch>& patches, std::uint32_t revision = 0);

/// A decoded payload (for tests and tools): faces, and every named attribute as float rows.
struct DecodedDracoPatch {
  int patch = -1;
  int format = 0;     ///< polymorph_format
  int keyframes = 0;  ///< format 3: K
  std::vector<int> patches;  ///< the payload's patches (one unless batched; from "patch_id")
  std::vector<std::array<int, 3>> faces;
  /// name -> per point values; format 2's control_1/control_2 are rebuilt from their offsets
  std::map<std::string, std::vector<std::vector<float>>> attributes;
  std::map<std::string, int> unique_ids;
  size_t points = 0;
};
/// \throw Error kParseError when the bytes are not a polymorph Draco patch.
DecodedDracoPatch decode_draco_patch(std::string_view bytes);

}  // namespace polymorph::exporter
