// The JSON side of trajectories: the feature file's "trajectories" and options.easing /
// tangent_blend / falloff, and their JSON form.

#include "polymorph/morph/trajectory.h"

#include <cmath>
#include <string>

#include "polymorph/core/error.h"

namespace polymorph::morph {
namespace {

Vec3 json_vec3(const nlohmann::json& j, const std::string& path) {
  if (!j.is_array() || j.size() != 3)
    throw Error(ErrorCode::kInvalidTrajectory, path + " must be an array of 3 numbers");
  Vec3 v;
  for (int i = 0; i < 3; ++i) {
    if (!j[static_cast<size_t>(i)].is_number())
      throw Error(ErrorCode::kInvalidTrajectory, path + "[" + std::to_string(i) + "] must be a number");
    v[i] = j[static_cast<size_t>(i)].get<double>();
    if (!std::isfinite(v[i]))
      throw Error(ErrorCode::kInvalidTrajectory, path + "[" + std::to_string(i) + "] must be finite");
  }
  return v;
}

}  // namespace

TrajectorySettings parse_trajectory_settings(const nlohmann::json& doc, int n_features) {
  TrajectorySettings s;
  if (!doc.is_object()) throw Error(ErrorCode::kInvalidTrajectory, "feature file must be a JSON object");
  if (doc.contains("trajectories")) {
    const auto& arr = doc["trajectories"];
    if (!arr.is_array()) throw Error(ErrorCode::kInvalidTrajectory, "trajectories must be an array");
    for (size_t i = 0; i < arr.size(); ++i) {
      const auto& e = arr[i];
      const std::string path = "trajectories[" + std::to_string(i) + "]";
      if (!e.is_object()) throw Error(ErrorCode::kInvalidTrajectory, path + " must be an object");
      for (const auto& [key, val] : e.items())
        if (key != "feature" && key != "tangent_a" && key != "tangent_b" && key != "start" && key != "end")
          throw Error(ErrorCode::kInvalidTrajectory, path + "." + key + ": unknown field");
      FeatureTrajectory ft;
      if (!e.contains("feature") || !e["feature"].is_number_integer())
        throw Error(ErrorCode::kInvalidTrajectory, path + ".feature must be an integer feature index");
      ft.feature = e["feature"].get<int>();
      if (ft.feature < 0 || (n_features >= 0 && ft.feature >= n_features))
        throw Error(ErrorCode::kInvalidTrajectory, path + ".feature: " + std::to_string(ft.feature) +
                                                       " is out of range (features: " + std::to_string(n_features) + ")");
      if (e.contains("tangent_a")) ft.tangent_a = json_vec3(e["tangent_a"], path + ".tangent_a");
      if (e.contains("tangent_b")) ft.tangent_b = json_vec3(e["tangent_b"], path + ".tangent_b");
      for (const char* key : {"start", "end"})
        if (e.contains(key) && !e[key].is_number())
          throw Error(ErrorCode::kInvalidTrajectory, path + "." + key + " must be a number");
      ft.start = e.value("start", 0.0);
      ft.end = e.value("end", 1.0);
      if (!(ft.start >= 0.0 && ft.end <= 1.0 && ft.start < ft.end))
        throw Error(ErrorCode::kInvalidTrajectory,
                    path + ": window [" + std::to_string(ft.start) + ", " + std::to_string(ft.end) +
                        "] must satisfy 0 <= start < end <= 1");
      for (size_t j = 0; j < s.features.size(); ++j)
        if (s.features[j].feature == ft.feature)
          throw Error(ErrorCode::kInvalidTrajectory, path + ".feature: feature " + std::to_string(ft.feature) +
                                                         " already has an entry (trajectories[" + std::to_string(j) + "])");
      s.features.push_back(ft);
    }
  }
  if (doc.contains("options") && doc["options"].is_object()) {
    const auto& o = doc["options"];
    if (o.contains("easing")) {
      if (!o["easing"].is_string()) throw Error(ErrorCode::kInvalidTrajectory, "options.easing must be a string");
      s.easing = Easing::parse(o["easing"].get<std::string>());
    }
    if (o.contains("tangent_blend")) {
      const std::string b = o["tangent_blend"].is_string() ? o["tangent_blend"].get<std::string>() : "";
      if (b == "offset") s.blend = TangentBlend::kOffset;
      else if (b == "absolute") s.blend = TangentBlend::kAbsolute;
      else throw Error(ErrorCode::kInvalidTrajectory, "options.tangent_blend must be \"offset\" or \"absolute\"");
    }
  }
  return s;
}

WeightOptions parse_weight_options(const nlohmann::json& doc) {
  WeightOptions w;
  if (!doc.is_object() || !doc.contains("options") || !doc["options"].is_object()) return w;
  const auto& o = doc["options"];
  if (!o.contains("falloff")) return w;
  const auto& f = o["falloff"];
  if (!f.is_object()) throw Error(ErrorCode::kInvalidTrajectory, "options.falloff must be an object {\"a\", \"b\"}");
  for (const auto& [key, val] : f.items()) {
    if (key != "a" && key != "b") throw Error(ErrorCode::kInvalidTrajectory, "options.falloff." + key + ": unknown field");
    if (!val.is_number()) throw Error(ErrorCode::kInvalidTrajectory, "options.falloff." + key + " must be a number");
  }
  w.a = f.value("a", 0.0);
  w.b = f.value("b", 2.0);
  if (!(w.b > 0.0)) throw Error(ErrorCode::kInvalidTrajectory, "options.falloff.b must be positive");
  if (w.a < 0.0) throw Error(ErrorCode::kInvalidTrajectory, "options.falloff.a must be >= 0 (0: automatic)");
  return w;
}

nlohmann::json trajectories_to_json(const TrajectorySettings& s) {
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& f : s.features) {
    nlohmann::json e = {{"feature", f.feature}, {"start", f.start}, {"end", f.end}};
    if (f.tangent_a) e["tangent_a"] = {(*f.tangent_a)[0], (*f.tangent_a)[1], (*f.tangent_a)[2]};
    if (f.tangent_b) e["tangent_b"] = {(*f.tangent_b)[0], (*f.tangent_b)[1], (*f.tangent_b)[2]};
    arr.push_back(e);
  }
  return arr;
}

}  // namespace polymorph::morph
