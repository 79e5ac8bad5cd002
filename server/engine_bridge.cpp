// Calls into the engine. Parts of the engine that are not in this build answer with an
// internal error that says what is missing (and /healthz reports them as false).

#include "engine_bridge.h"

#include "polymorph/core/error.h"

namespace polymorph::server {

struct MeshEngineState {};
struct MorphState {};

namespace {
[[noreturn]] void missing(const std::string& what, const std::string& module) {
  throw Error(ErrorCode::kInternal, "this polymorphd build has no " + what + " (engine module '" + module + "' is missing)",
              {{"missing", module}});
}
}  // namespace

EngineCaps engine_caps() { return EngineCaps{}; }

nlohmann::json engine_caps_json() {
  EngineCaps c = engine_caps();
  return {{"path", c.path}, {"decompose", c.decompose}, {"morph", c.morph}, {"trajectories", c.trajectories}};
}

std::shared_ptr<MeshEngineState> make_mesh_engine_state(const SurfaceMesh&) {
  return std::make_shared<MeshEngineState>();
}

PathAnswer shortest_path(MeshEngineState&, const SurfaceMesh&, int, int) { missing("path finder", "features"); }

void check_features(const SurfaceMesh&, const SurfaceMesh&, const nlohmann::json&) {
  missing("feature file parser", "features");
}

nlohmann::json decompose(const SurfaceMesh&, const SurfaceMesh&, const nlohmann::json&, const std::atomic<bool>*) {
  missing("decomposition", "decompose");
}

MorphOutput morph(const SurfaceMesh&, const SurfaceMesh&, const nlohmann::json&, const MorphCallbacks&) {
  missing("morph pipeline", "pipeline");
}

MorphOutput retrajectory(MorphState&, const nlohmann::json&) { missing("trajectory recompute", "morph"); }

}  // namespace polymorph::server
