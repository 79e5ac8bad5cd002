#include "polymorph/features/feature_spec.h"

#include <cmath>
#include <limits>
#include <map>
#include <set>

namespace polymorph {

namespace {

[[noreturn]] void fail(const std::string& path, const std::string& msg) {
  throw Error(ErrorCode::kInvalidFeatures, path + ": " + msg, {{"field", path}});
}

std::string type_name(const nlohmann::json& j) { return j.type_name(); }

void only_keys(const nlohmann::json& obj, const std::string& path, std::initializer_list<const char*> keys) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (const char* k : keys) ok = ok || it.key() == k;
    if (!ok) {
      std::string allowed;
      for (const char* k : keys) allowed += std::string(allowed.empty() ? "" : ", ") + k;
      fail(path.empty() ? it.key() : path + "." + it.key(), "unknown field (allowed: " + allowed + ")");
    }
  }
}

int as_index(const nlohmann::json& j, const std::string& path) {
  if (!j.is_number_integer() && !j.is_number_unsigned()) {
    if (j.is_number_float()) {
      const double d = j.get<double>();
      if (std::floor(d) == d && d >= 0 && d < 1e9) return static_cast<int>(d);
    }
    fail(path, "expected a non-negative integer, got " + type_name(j));
  }
  const long long v = j.get<long long>();
  if (v < 0) fail(path, "must not be negative (got " + std::to_string(v) + ")");
  if (v > std::numeric_limits<int>::max()) fail(path, "is too large (" + std::to_string(v) + ")");
  return static_cast<int>(v);
}

FeatureSide parse_side(const nlohmann::json& j, const std::string& path) {
  FeatureSide s;
  if (j.is_number()) {
    s.vertex = as_index(j, path);
    return s;
  }
  if (j.is_array()) {
    if (j.size() != 3) fail(path, "a point needs 3 coordinates, got " + std::to_string(j.size()));
    Vec3 p;
    for (int k = 0; k < 3; ++k) {
      const auto& c = j[static_cast<size_t>(k)];
      const std::string cp = path + "[" + std::to_string(k) + "]";
      if (!c.is_number()) fail(cp, "expected a number, got " + type_name(c));
      p[k] = c.get<double>();
      if (!std::isfinite(p[k])) fail(cp, "is not finite");
    }
    s.point = p;
    return s;
  }
  fail(path, "expected a vertex id or an [x, y, z] point, got " + type_name(j));
}

std::vector<int> parse_index_list(const nlohmann::json& j, const std::string& path, size_t min_size,
                                  size_t n_features) {
  if (!j.is_array()) fail(path, "expected an array of feature indices, got " + type_name(j));
  if (j.size() < min_size)
    fail(path, "needs at least " + std::to_string(min_size) + " features, got " + std::to_string(j.size()));
  std::vector<int> out;
  for (size_t i = 0; i < j.size(); ++i) {
    const std::string p = path + "[" + std::to_string(i) + "]";
    const int f = as_index(j[i], p);
    if (static_cast<size_t>(f) >= n_features)
      fail(p, "feature " + std::to_string(f) + " is out of range (" + std::to_string(n_features) + " features)");
    out.push_back(f);
  }
  return out;
}

}  // namespace

FeatureSpec parse_features(const nlohmann::json& j) {
  FeatureSpec spec;
  if (!j.is_object()) fail("(root)", "expected an object, got " + type_name(j));
  // trajectories: morph/trajectory.h; meshes: which meshes the web page saved the file for
  // ({"a": {"id", "name"}, "b": ...}); suggestions, alignment: what `polymorph suggest` added
  // (correspond/suggest.h). Kept for people and tools, not used by the morph.
  only_keys(j, "", {"features", "chains", "multichains", "loops", "options", "trajectories", "meshes", "suggestions", "alignment"});
  if (j.contains("meshes") && !j["meshes"].is_object()) fail("meshes", "expected an object, got " + type_name(j["meshes"]));
  if (j.contains("suggestions") && !j["suggestions"].is_array())
    fail("suggestions", "expected an array, got " + type_name(j["suggestions"]));
  if (j.contains("alignment") && !j["alignment"].is_object()) fail("alignment", "expected an object, got " + type_name(j["alignment"]));
  if (!j.contains("features")) fail("features", "is required");
  const auto& fs = j["features"];
  if (!fs.is_array()) fail("features", "expected an array, got " + type_name(fs));
  for (size_t i = 0; i < fs.size(); ++i) {
    const std::string p = "features[" + std::to_string(i) + "]";
    const auto& f = fs[i];
    if (!f.is_object()) fail(p, "expected an object {\"a\": ..., \"b\": ...}, got " + type_name(f));
    only_keys(f, p, {"a", "b"});
    if (!f.contains("a")) fail(p + ".a", "is required");
    if (!f.contains("b")) fail(p + ".b", "is required");
    spec.features.push_back({parse_side(f["a"], p + ".a"), parse_side(f["b"], p + ".b")});
  }
  const size_t nf = spec.features.size();
  std::map<std::pair<int, int>, std::string> joined;
  auto add_chain = [&](int a, int b, const std::string& origin, const std::string& second_path) {
    if (a == b) fail(second_path, "chain from feature " + std::to_string(a) + " to itself");
    const auto key = std::minmax(a, b);
    auto it = joined.find(key);
    if (it != joined.end())
      fail(origin, "features " + std::to_string(a) + " and " + std::to_string(b) +
                       " are already joined by " + it->second);
    joined.emplace(key, origin);
    spec.chains.push_back({a, b, origin});
  };
  if (j.contains("chains")) {
    const auto& cs = j["chains"];
    if (!cs.is_array()) fail("chains", "expected an array of [i, j] pairs, got " + type_name(cs));
    for (size_t i = 0; i < cs.size(); ++i) {
      const std::string p = "chains[" + std::to_string(i) + "]";
      if (cs[i].is_array() && cs[i].size() != 2) fail(p, "a chain joins exactly 2 features, got " + std::to_string(cs[i].size()));
      auto ids = parse_index_list(cs[i], p, 2, nf);
      add_chain(ids[0], ids[1], p, p + "[1]");
    }
  }
  for (const char* key : {"multichains", "loops"}) {
    if (!j.contains(key)) continue;
    const bool loop = std::string(key) == "loops";
    const auto& ms = j[key];
    if (!ms.is_array()) fail(key, "expected an array of feature index lists, got " + type_name(ms));
    for (size_t i = 0; i < ms.size(); ++i) {
      const std::string p = std::string(key) + "[" + std::to_string(i) + "]";
      auto ids = parse_index_list(ms[i], p, loop ? 3 : 2, nf);
      const size_t n = ids.size();
      for (size_t k = 0; k + 1 < n + (loop ? 1 : 0); ++k) {
        const size_t k2 = (k + 1) % n;
        add_chain(ids[k], ids[k2], p + "[" + std::to_string(k) + ".." + std::to_string(k2) + "]",
                  p + "[" + std::to_string(k2) + "]");
      }
    }
  }
  if (j.contains("options")) {
    const auto& o = j["options"];
    if (!o.is_object()) fail("options", "expected an object, got " + type_name(o));
    // easing, tangent_blend, falloff: morph/trajectory.h; interpolation, pose_scale, keyframes:
    // pipeline/morph_request.h
    only_keys(o, "options",
              {"routing", "straighten", "complete_net", "easing", "tangent_blend", "falloff", "interpolation", "pose_scale", "keyframes"});
    if (o.contains("routing")) {
      const auto& r = o["routing"];
      if (!r.is_string()) fail("options.routing", "expected \"consistent\" or \"sequential\", got " + type_name(r));
      const std::string s = r.get<std::string>();
      if (s == "consistent") spec.options.routing = Routing::kConsistent;
      else if (s == "sequential") spec.options.routing = Routing::kSequential;
      else fail("options.routing", "expected \"consistent\" or \"sequential\", got \"" + s + "\"");
    }
    if (o.contains("straighten")) {
      if (!o["straighten"].is_boolean()) fail("options.straighten", "expected true or false, got " + type_name(o["straighten"]));
      spec.options.straighten = o["straighten"].get<bool>();
    }
    if (o.contains("complete_net")) {
      if (!o["complete_net"].is_boolean()) fail("options.complete_net", "expected true or false, got " + type_name(o["complete_net"]));
      spec.options.complete_net = o["complete_net"].get<bool>();
    }
  }
  return spec;
}

nlohmann::json to_json(const FeatureSpec& spec) {
  nlohmann::json j;
  auto side = [](const FeatureSide& s) -> nlohmann::json {
    if (s.point) return {(*s.point)[0], (*s.point)[1], (*s.point)[2]};
    return s.vertex;
  };
  j["features"] = nlohmann::json::array();
  for (const auto& f : spec.features) j["features"].push_back({{"a", side(f.a)}, {"b", side(f.b)}});
  j["chains"] = nlohmann::json::array();
  for (const auto& c : spec.chains) j["chains"].push_back({c.from, c.to});
  j["options"] = {{"routing", spec.options.routing == Routing::kConsistent ? "consistent" : "sequential"},
                  {"straighten", spec.options.straighten},
                  {"complete_net", spec.options.complete_net}};
  return j;
}

Vertex nearest_vertex(const SurfaceMesh& mesh, const Vec3& p) {
  int best = -1;
  double bd = std::numeric_limits<double>::infinity();
  const auto& pos = mesh.positions();
  for (size_t i = 0; i < pos.size(); ++i) {
    if (mesh.is_isolated(Vertex(static_cast<int>(i)))) continue;
    const double d = (pos[i] - p).squaredNorm();
    if (d < bd) {
      bd = d;
      best = static_cast<int>(i);
    }
  }
  return Vertex(best);
}

std::vector<Vertex> resolve_features(const FeatureSpec& spec, const SurfaceMesh& mesh, char side) {
  std::vector<Vertex> out;
  std::map<int, size_t> used;
  const std::string mesh_name = side == 'a' ? "A" : "B";
  for (size_t i = 0; i < spec.features.size(); ++i) {
    const FeatureSide& s = side == 'a' ? spec.features[i].a : spec.features[i].b;
    const std::string p = "features[" + std::to_string(i) + "]." + side;
    Vertex v;
    if (s.point) {
      v = nearest_vertex(mesh, *s.point);
      if (!v.is_valid()) fail(p, "mesh " + mesh_name + " has no vertices to snap to");
    } else {
      if (s.vertex < 0 || static_cast<size_t>(s.vertex) >= mesh.n_vertices())
        fail(p, "vertex " + std::to_string(s.vertex) + " is out of range (mesh " + mesh_name + " has " +
                    std::to_string(mesh.n_vertices()) + " vertices)");
      v = Vertex(s.vertex);
      if (mesh.is_isolated(v)) fail(p, "vertex " + std::to_string(s.vertex) + " of mesh " + mesh_name + " is in no face");
    }
    auto [it, fresh] = used.emplace(v.idx(), i);
    if (!fresh)
      fail(p, std::string(s.point ? "snaps to " : "is ") + "vertex " + std::to_string(v.idx()) + " of mesh " +
                  mesh_name + ", already used by features[" + std::to_string(it->second) + "]." + side);
    out.push_back(v);
  }
  return out;
}

}  // namespace polymorph
