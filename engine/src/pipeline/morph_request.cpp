// One parse of a morph's feature file (pipeline/morph_request.h).

#include "polymorph/pipeline/morph_request.h"

#include "polymorph/core/error.h"
#include "polymorph/export/texture.h"

namespace polymorph::pipeline {

MorphRequest parse_morph_request(const nlohmann::json& feature_doc) {
  MorphRequest req;
  req.spec = parse_features(feature_doc);
  req.trajectories = morph::parse_trajectory_settings(feature_doc, static_cast<int>(req.spec.features.size()));
  req.weights = morph::parse_weight_options(feature_doc);
  parse_interpolation_options(feature_doc, req);
  return req;
}

void parse_interpolation_options(const nlohmann::json& doc, MorphRequest& req) {
  if (!doc.is_object() || !doc.contains("options") || !doc["options"].is_object()) return;
  const nlohmann::json& o = doc["options"];
  auto fail = [](const std::string& field, const std::string& what) {
    throw Error(ErrorCode::kInvalidFeatures, field + ": " + what, {{"field", field}});
  };
  if (o.contains("interpolation")) {
    const auto& v = o["interpolation"];
    if (!v.is_string() || (v != "linear" && v != "rigid" && v != "arap"))
      fail("options.interpolation", "expected \"linear\", \"rigid\" or \"arap\", got " + v.dump());
    req.interpolation.mode = morph::parse_interpolation(v.get<std::string>());
  }
  if (o.contains("pose_scale")) {
    if (!o["pose_scale"].is_boolean()) fail("options.pose_scale", "expected true or false, got " + o["pose_scale"].dump());
    req.interpolation.scale = o["pose_scale"].get<bool>();
  }
  if (o.contains("keyframes")) {
    const auto& v = o["keyframes"];
    const int most = req.interpolation.mode == morph::Interpolation::kArap ? morph::kMaxArapKeyframes : 1000;
    if (!v.is_number_integer() || v.get<long long>() < 2 || v.get<long long>() > most)
      fail("options.keyframes", "expected an integer in 2.." + std::to_string(most) + ", got " + v.dump());
    req.output.keyframes = v.get<int>();
  }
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
