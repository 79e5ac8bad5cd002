// Calls into the engine. Parts of the engine that are not in this build answer with an
// internal error that says what is missing (and /healthz reports them as false).

#include "engine_bridge.h"

#include "polymorph/core/error.h"
#include "polymorph/decompose/decompose.h"
#include "polymorph/features/feature_spec.h"
#include "polymorph/features/path_finder.h"

namespace polymorph::server {

struct MeshEngineState {
  explicit MeshEngineState(const SurfaceMesh& mesh) : finder(mesh) {}
  PathFinder finder;
};
struct MorphState {};

namespace {
[[noreturn]] void missing(const std::string& what, const std::string& module) {
  throw Error(ErrorCode::kInternal, "this polymorphd build has no " + what + " (engine module '" + module + "' is missing)",
              {{"missing", module}});
}

nlohmann::json points_json(const SurfaceMesh& m, const std::vector<Vertex>& path) {
  nlohmann::json pts = nlohmann::json::array();
  for (Vertex v : path) {
    const Vec3& p = m.position(v);
    pts.push_back({p.x(), p.y(), p.z()});
  }
  return pts;
}

nlohmann::json ids_json(const std::vector<Vertex>& path) {
  nlohmann::json ids = nlohmann::json::array();
  for (Vertex v : path) ids.push_back(v.idx());
  return ids;
}
}  // namespace

EngineCaps engine_caps() { return EngineCaps{true, true, false, false}; }

nlohmann::json engine_caps_json() {
  EngineCaps c = engine_caps();
  return {{"path", c.path}, {"decompose", c.decompose}, {"morph", c.morph}, {"trajectories", c.trajectories}};
}

std::shared_ptr<MeshEngineState> make_mesh_engine_state(const SurfaceMesh& mesh) {
  return std::make_shared<MeshEngineState>(mesh);
}

PathAnswer shortest_path(MeshEngineState& state, const SurfaceMesh&, int from, int to) {
  PathResult r = state.finder.shortest_path(from, to);
  if (!r.found())
    throw Error(ErrorCode::kRoutingFailed, "no edge path from vertex " + std::to_string(from) + " to vertex " + std::to_string(to),
                {{"from", from}, {"to", to}});
  PathAnswer out;
  out.length = r.length;
  for (Vertex v : r.vertices) out.vertices.push_back(v.idx());
  return out;
}

void check_features(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features) {
  FeatureSpec spec = parse_features(features);
  resolve_features(spec, a, 'a');
  resolve_features(spec, b, 'b');
}

nlohmann::json decompose(const SurfaceMesh& a, const SurfaceMesh& b, const nlohmann::json& features,
                         const std::atomic<bool>* cancel) {
  FeatureSpec spec = parse_features(features);
  spec.options.cancel = cancel;
  Decomposition d = polymorph::decompose(a, b, spec);
  nlohmann::json patches = nlohmann::json::array();
  for (const Patch& p : d.patches) {
    nlohmann::json chains = nlohmann::json::array(), reversed = nlohmann::json::array();
    for (const PatchSide& s : p.sides) {
      chains.push_back(s.chain);
      reversed.push_back(s.reversed);
    }
    patches.push_back({{"chains", chains}, {"reversed", reversed}, {"faces_a", p.faces_a.size()}, {"faces_b", p.faces_b.size()}});
  }
  nlohmann::json chains = nlohmann::json::array();
  for (const Chain& c : d.chains)
    chains.push_back({{"from", c.from},
                      {"to", c.to},
                      {"path_a", ids_json(c.path_a)},
                      {"path_b", ids_json(c.path_b)},
                      {"points_a", points_json(d.mesh_a, c.path_a)},
                      {"points_b", points_json(d.mesh_b, c.path_b)},
                      {"added", c.added}});
  nlohmann::json feats = nlohmann::json::array();
  for (size_t i = 0; i < d.feature_a.size() && i < d.feature_b.size(); ++i)
    feats.push_back({{"a", d.feature_a[i].idx()}, {"b", d.feature_b[i].idx()}});
  return {{"patches", patches},
          {"chains", chains},
          {"features", feats},
          {"face_patch_a", d.face_patch_a},
          {"face_patch_b", d.face_patch_b},
          {"genus", d.genus},
          {"warnings", d.warnings}};
}

MorphOutput morph(const SurfaceMesh&, const SurfaceMesh&, const nlohmann::json&, const MorphCallbacks&) {
  missing("morph pipeline", "pipeline");
}

MorphOutput retrajectory(MorphState&, const nlohmann::json&) { missing("trajectory recompute", "morph"); }

}  // namespace polymorph::server
