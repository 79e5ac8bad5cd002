// The exporters over a finished Morph and the one `output` stats writer (pipeline/outputs.h).

#include "polymorph/pipeline/outputs.h"

#include <optional>

namespace polymorph::pipeline {

GlbOutput write_glb(const Morph& m) {
  exporter::MorphGlbOptions opt;
  opt.keyframes = m.output.keyframes;
  opt.fallback_keyframes = m.output.fallback_keyframes;
  opt.threads = m.threads;
  opt.attributes = m.attributes ? &*m.attributes : nullptr;
  opt.keyframes_solved = m.keyframes ? &*m.keyframes : nullptr;
  if (m.texture_a) opt.texture_a = m.texture_a->image;
  if (m.texture_b) opt.texture_b = m.texture_b->image;
  GlbOutput out;
  out.bytes = exporter::write_morph_glb(m.merged, m.trajectories, opt, &out.info);
  return out;
}

DracoOutput encode_draco(const Morph& m) {
  exporter::DracoPatchOptions opt;
  opt.batch_points = m.output.draco_batch_points;
  opt.keyframes = m.keyframes ? &*m.keyframes : nullptr;
  opt.threads = m.threads;
  // The stream always carries normals of A and B (the page shades with them): the carried
  // attributes when an input has any, else area-weighted vertex normals of the refined inputs.
  std::optional<morph::MorphAttributes> normals;
  if (!m.attributes) {
    morph::AttributeOptions only_normals;
    only_normals.colors = only_normals.uvs = false;
    normals = morph::carry_attributes(m.merged, m.decomposition.mesh_a, m.decomposition.mesh_b, only_normals);
  }
  DracoOutput out;
  out.payloads = exporter::encode_draco_patches(m.merged, m.trajectories, opt, m.attributes ? &*m.attributes : &*normals);
  for (const auto& p : out.payloads) {
    out.raw_float32_bytes += p.raw_bytes;
    out.payload_bytes += p.bytes.size();
  }
  out.frame_bytes = draco_stream(out).size();
  return out;
}

std::string draco_stream(const DracoOutput& draco, std::uint32_t revision) {
  return exporter::stream_frames(draco.payloads, revision);
}

std::vector<Vec3> frame_positions(const Morph& m, double time) {
  return m.keyframes ? m.keyframes->positions(time) : m.trajectories.positions(time);
}

nlohmann::json output_stats(const Morph& m, const GlbOutput& glb, const DracoOutput* draco) {
  nlohmann::json out = {{"bytes", glb.bytes.size()},
                        {"glb_bytes", glb.bytes.size()},
                        {"mode", glb.info.bezier ? "bezier" : "keyshapes"},
                        {"targets", glb.info.targets},
                        {"vertices", glb.info.vertices},
                        {"primitives", glb.info.primitives},
                        {"textures", m.textures}};
  if (draco) {
    const double ratio = draco->raw_float32_bytes
                             ? static_cast<double>(draco->payload_bytes) / static_cast<double>(draco->raw_float32_bytes)
                             : 0.0;
    out["draco_bytes"] = draco->payload_bytes;
    out["draco"] = {{"bytes", draco->frame_bytes},
                    {"payload_bytes", draco->payload_bytes},
                    {"raw_float32_bytes", draco->raw_float32_bytes},
                    {"ratio", ratio},
                    {"frames", draco->payloads.size()},
                    {"patches", m.decomposition.patches.size()},
                    {"batch_points", m.output.draco_batch_points}};
  }
  return out;
}

}  // namespace polymorph::pipeline
