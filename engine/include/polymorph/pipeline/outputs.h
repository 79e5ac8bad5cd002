#pragma once
// What a finished Morph is written as, for every front end (docs/ARCHITECTURE.md, "Outputs"):
// the .glb with its morph targets or key shapes, the Draco stream (proto/stream-frames.md), static
// frames, and the one `output` stats object that `polymorph morph --stats` and a job's stats share.
// Bytes only: the CLI writes them to files, polymorphd to its blob store and sockets.

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/export/draco.h"
#include "polymorph/export/gltf.h"
#include "polymorph/pipeline/morph.h"

namespace polymorph::pipeline {

struct GlbOutput {
  std::string bytes;
  exporter::MorphGlbInfo info;
};

/// The morph as a .glb (exact Bezier morph targets, or key shapes when timing differs per
/// feature or Morph::output.keyframes asks for them), with the carried attributes and textures.
GlbOutput write_glb(const Morph& morph);

struct DracoOutput {
  std::vector<exporter::DracoPatch> payloads;  ///< in patch order, batched by output.draco_batch_points
  size_t raw_float32_bytes = 0;                ///< the same data as float32 attributes + uint32 indices
  size_t payload_bytes = 0;                    ///< sum of the Draco buffers
  size_t frame_bytes = 0;                      ///< payloads plus one stream frame header each
};

/// The morph's final Draco payloads (what the stream and `--draco` carry), with normals of A and
/// B always (the carried attributes, else area-weighted vertex normals).
DracoOutput encode_draco(const Morph& morph);

/// The stream of PMPF frames of `draco` for trajectory revision `revision` (`--draco`'s file,
/// a job's result.drc).
std::string draco_stream(const DracoOutput& draco, std::uint32_t revision = 0);

/// Merged-mesh positions at `time` in [0, 1] (a static frame), and the merged faces.
std::vector<Vec3> frame_positions(const Morph& morph, double time);

/// The `output` stats: {"bytes", "glb_bytes", "mode": bezier|keyshapes, "targets", "vertices",
/// "primitives", "textures"} and, when `draco` is given, "draco_bytes" and "draco": {"bytes",
/// "payload_bytes", "raw_float32_bytes", "ratio", "frames", "patches", "batch_points"}.
/// Front ends add where they wrote things ("glb" path, "draco.path", "frames").
nlohmann::json output_stats(const Morph& morph, const GlbOutput& glb, const DracoOutput* draco);

}  // namespace polymorph::pipeline
