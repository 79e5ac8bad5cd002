#pragma once
// Morph jobs as the routes see them: the job queue (job_queue.h: queue, workers, persistence,
// trajectory revisions) wired to the streams of the jobs (stream_hub.h: subscribers, replay,
// follow streams).

#include <map>
#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "config.h"
#include "job_json.h"
#include "job_queue.h"
#include "mesh_cache.h"
#include "metrics.h"
#include "store.h"
#include "stream_frames.h"
#include "stream_hub.h"

namespace polymorph::server {

class JobManager {
 public:
  JobManager(Store& store, MeshCache& meshes, Metrics& metrics, const ServerConfig& cfg);
  ~JobManager();

  /// Re-queues jobs left running by a previous process, queues waiting ones, starts workers.
  void start() { queue_.start(); }
  /// Cancels running jobs (they go back to queued in the store), joins the workers and closes
  /// the follow streams.
  void stop();

  /// \throw ServiceError kOverloaded (queue full), Error kLimitExceeded (per-client limit; details.limit).
  JobRecord submit(JobRecord rec) { return queue_.submit(std::move(rec)); }
  std::optional<JobRecord> get(const std::string& id) { return queue_.get(id); }
  /// Cancels a queued job at once, flags a running one. \throw ServiceError kNotFound, kConflict.
  JobRecord cancel(const std::string& id) { return queue_.cancel(id); }
  /// Sends hello + finished patches, then live events. false when the job does not exist.
  /// `follow`: after `done` the sink stays open and gets every later revision (a trajectory
  /// update): its `patch` events and frames, then a `revision` event (proto/stream-frames.md).
  bool subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow = false);
  /// New trajectories for a done job: a new revision, sent to the job's follow streams. Runs on
  /// the calling thread. \throw ServiceError kNotFound, kConflict (not done); engine errors.
  JobRecord update_trajectories(const std::string& id, const nlohmann::json& body) {
    return queue_.update_trajectories(id, body);
  }

  size_t waiting() const { return queue_.waiting(); }
  std::map<std::string, long> counts_by_state() { return queue_.counts_by_state(); }

 private:
  StreamHub hub_;    // before queue_: the queue publishes to it until its workers are joined
  JobQueue queue_;
  JobBoard* board_;  ///< PostgreSQL: the streams come from the board's feed
};

}  // namespace polymorph::server
