// One parse of a morph's feature file (pipeline/morph_request.h).

#include "polymorph/pipeline/morph_request.h"

#include "polymorph/export/texture.h"

namespace polymorph::pipeline {

MorphRequest parse_morph_request(const nlohmann::json& feature_doc) {
  MorphRequest req;
  req.spec = parse_features(feature_doc);
  req.trajectories = morph::parse_trajectory_settings(feature_doc, static_cast<int>(req.spec.features.size()));
  req.weights = morph::parse_weight_options(feature_doc);
  return req;
}

std::optional<InputTexture> gltf_base_color_texture(std::string_view bytes, bool binary, char side,
                                                    std::vector<std::string>* warnings) {
  const auto tex = exporter::find_base_color_texture(bytes, binary);
  if (!tex) return std::nullopt;
  const std::string which = std::string("mesh ") + static_cast<char>(side == 'b' || side == 'B' ? 'B' : 'A');
  std::string problem = tex->problem;
  if (problem.empty() && tex->data.empty())
    problem = "the image is a separate file ('" + tex->uri + "'); embed it in the glTF or upload a .glb";
  if (!problem.empty()) {
    if (warnings) warnings->push_back(which + ": texture " + tex->name + " not used: " + problem);
    return std::nullopt;
  }
  return InputTexture{tex->name, tex->data};
}

}  // namespace polymorph::pipeline
