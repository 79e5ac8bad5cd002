#include "job_json.h"

#include <algorithm>
#include <string>

namespace polymorph::server {

namespace {

nlohmann::json job_fields(const JobRecord& j) {
  const std::string self = "/api/v1/jobs/" + j.id;
  nlohmann::json patches = {{"total", j.patches_total >= 0 ? nlohmann::json(j.patches_total) : nlohmann::json(nullptr)},
                            {"done", j.patches_done}};
  return {{"id", j.id},
          {"state", std::string(job_state_name(j.state))},
          {"stage", j.stage.empty() ? nlohmann::json(nullptr) : nlohmann::json(j.stage)},
          {"progress", std::clamp(j.progress, 0.0, 1.0)},
          {"mesh_a", j.mesh_a},
          {"mesh_b", j.mesh_b},
          {"created_at", j.created_at},
          {"updated_at", j.updated_at},
          {"attempts", j.attempts},
          {"revision", j.revision},
          {"patches", patches},
          {"stats", j.stats.is_object() ? j.stats : nlohmann::json(nullptr)},
          {"error", j.error.is_object() ? j.error : nlohmann::json(nullptr)},
          {"links",
           {{"self", self}, {"stream", self + "/stream"}, {"result_glb", self + "/result.glb"}, {"result_drc", self + "/result.drc"}}}};
}

}  // namespace

nlohmann::json job_json(const JobRecord& j) {
  nlohmann::json out = job_fields(j);
  if (!j.node.empty()) out["node"] = j.node;  // several nodes on one database: who runs (ran) it
  return out;
}

nlohmann::json final_event(const JobRecord& j) {
  if (j.state == JobState::kDone) return {{"type", "done"}, {"job", job_json(j)}};
  if (j.state == JobState::kCanceled) return {{"type", "canceled"}, {"job", job_json(j)}};
  nlohmann::json err = j.error.is_object() ? j.error
                                           : nlohmann::json{{"code", "internal"}, {"message", "job failed"}, {"details", nlohmann::json::object()}};
  return {{"type", "failed"}, {"job", job_json(j)}, {"error", err}};
}

}  // namespace polymorph::server
