#pragma once
// Jobs as the JSON of the API: the job record (job.schema.json) and the event that ends its
// stream.

#include <nlohmann/json.hpp>

#include "store.h"

namespace polymorph::server {

/// Job as JSON (job.schema.json).
nlohmann::json job_json(const JobRecord& j);

/// The event that ends the stream of a job in a terminal state: `done`, `canceled` or
/// `failed` (with the job's error, or a generic internal one when it has none).
nlohmann::json final_event(const JobRecord& j);

}  // namespace polymorph::server
