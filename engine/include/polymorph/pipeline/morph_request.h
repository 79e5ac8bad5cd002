#pragma once
// What a morph is asked for, parsed once (docs/ARCHITECTURE.md, "Pipeline"): the feature net, the
// trajectory settings and falloff from the same feature file, the pipeline's options, the inputs'
// textures and the output choices. The CLI (`polymorph morph`, `polymorph example`) and the server's
// job worker build one from the feature file JSON plus their flags or job fields, then hand it to
// pipeline::run (pipeline/morph.h). Every field is checked here, before any long stage runs.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "polymorph/export/gltf.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/morph/interpolation.h"
#include "polymorph/morph/trajectory.h"
#include "polymorph/pipeline/pipeline.h"

namespace polymorph::pipeline {

/// A base color image given to one input (a flag, a glTF's own material, an upload's texture).
struct InputTexture {
  std::string name;              ///< what the stats report (file name or the glTF image's name)
  exporter::TextureImage image;  ///< PNG or JPEG bytes
};

/// What the exporters write (pipeline/outputs.h).
struct OutputOptions {
  int keyframes = 0;                ///< > 0: the glb always has K key shapes (--keyframes K)
  int fallback_keyframes = 16;      ///< K when timing differs per feature and keyframes is 0
  size_t draco_batch_points = 4096; ///< small patches share a Draco payload up to this many points (0: one per patch)
  int self_intersection_samples = 0;  ///< > 0: check self-intersections at this many times (stats)
};

struct MorphRequest {
  FeatureSpec spec;                        ///< features, chains, net options
  morph::TrajectorySettings trajectories;  ///< per-feature tangents and timing, easing
  morph::WeightOptions weights;            ///< Beier-Neely falloff of the trajectory blend
  morph::InterpolationOptions interpolation;  ///< linear (the Beziers as they are) or rigid (--interpolation)
  PipelineOptions pipeline;                ///< mapping, align, overlay, threads, checks
  std::optional<InputTexture> texture_a, texture_b;
  OutputOptions output;
  std::vector<std::string> warnings;       ///< found while building the request (e.g. a texture not used)
};

/// One parse of a feature file document (proto/schemas/features.schema.json): parse_features,
/// parse_trajectory_settings and parse_weight_options over the same JSON. The pipeline options
/// keep their defaults; front ends set them from their flags afterwards.
/// \throw Error kInvalidFeatures / kInvalidTrajectory naming the field path.
MorphRequest parse_morph_request(const nlohmann::json& feature_doc);

/// The feature file's "options": "interpolation" (linear | rigid | arap), "pose_scale" (bool) and
/// "keyframes" (2..1000; arap 2..64) into `req` (what polymorphd's job fields of the same names
/// become). Absent keys keep what `req` has. \throw Error kInvalidFeatures naming the field.
void parse_interpolation_options(const nlohmann::json& feature_doc, MorphRequest& req);

/// The base color texture of a glTF input held in memory (an upload): the image its first
/// material uses. nullopt when there is none. When the image cannot be used from these bytes
/// alone (a separate image file, a separate .bin buffer) a warning naming it is appended to
/// `warnings` ("mesh A: texture NAME not used: ...") and nullopt returned; the CLI resolves
/// files beside a .gltf itself (it may read files, the engine's algorithms may not).
std::optional<InputTexture> gltf_base_color_texture(std::string_view bytes, bool binary, char side,
                                                    std::vector<std::string>* warnings);

}  // namespace polymorph::pipeline
