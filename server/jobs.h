#pragma once
// Morph jobs: a bounded queue, job worker threads, live progress, WebSocket subscribers,
// cancellation into the engine, persistence and recovery after a restart.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "config.h"
#include "engine_bridge.h"
#include "mesh_cache.h"
#include "metrics.h"
#include "store.h"

namespace polymorph::server {

/// Where stream messages go (a WebSocket session). Calls come from any thread, in order;
/// implementations queue them and must not block.
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  virtual void send_text(std::string json) = 0;
  virtual void send_binary(std::shared_ptr<const std::string> bytes) = 0;
  /// No more messages: close the stream after the queued ones are written.
  virtual void finish() = 0;
};

/// Job as JSON (job.schema.json).
nlohmann::json job_json(const JobRecord& j);

/// A binary stream frame: the envelope of proto/stream-frames.md around one Draco payload.
std::string encode_frame(int patch, int patches_total, int revision, const std::string& payload);

class JobManager {
 public:
  JobManager(Store& store, MeshCache& meshes, Metrics& metrics, const ServerConfig& cfg);
  ~JobManager();

  /// Re-queues jobs left running by a previous process, queues waiting ones, starts workers.
  void start();
  /// Cancels running jobs (they go back to queued in the store) and joins the workers.
  void stop();

  /// Queues a new job (record filled by the caller: id, meshes, features, client).
  /// \throw Error kOverloaded (queue full), kLimitExceeded (per-client limit; details.limit).
  JobRecord submit(JobRecord rec);
  std::optional<JobRecord> get(const std::string& id);
  /// Cancels a queued job at once, flags a running one. \throw kNotFound, kConflict.
  JobRecord cancel(const std::string& id);
  /// Sends hello + finished patches, then live events. false when the job does not exist.
  /// `follow`: after `done` the sink stays open and gets every later revision (a trajectory
  /// update): its `patch` events and frames, then a `revision` event (proto/stream-frames.md).
  bool subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow = false);
  /// New trajectories for a done job: a new revision, sent to the job's follow streams. Runs on
  /// the calling thread. \throw kNotFound, kConflict (not done), engine errors.
  JobRecord update_trajectories(const std::string& id, const nlohmann::json& body);

  size_t waiting() const;
  std::map<std::string, long> counts_by_state();

 private:
  /// One binary frame of the stream: a Draco payload of one patch or of a batch of patches.
  struct Frame {
    std::vector<int> patches;                  ///< in patch order; patches.front() is the envelope's `patch`
    std::shared_ptr<const std::string> bytes;  ///< envelope + payload
  };
  /// A stream of a queued or running job.
  struct Subscriber {
    std::weak_ptr<StreamSink> sink;
    bool follow = false;  ///< stays open after `done` (moves to followers_)
  };
  struct Live {
    std::mutex mu;
    std::atomic<bool> cancel{false};
    JobRecord rec;
    int frames_revision = 0;
    int patches_total = 0;
    std::vector<Frame> frames;  ///< sent so far, in patch order (what a late subscriber gets)
    std::vector<Subscriber> sinks;
    double last_event_ms = 0;
  };

  void worker_loop();
  void run_job(const std::shared_ptr<Live>& live);
  /// Sends to every sink (live->mu held); drops dead ones.
  void publish_text(Live& live, const nlohmann::json& event);
  void publish_frame(Live& live, const Frame& frame, bool replay);
  /// Sends the final event and closes the sinks; with keep_followers (a done job) the follow
  /// sinks stay open and move to followers_.
  void finish_sinks(Live& live, const nlohmann::json& final_event, bool keep_followers = false);
  /// Sends a new revision's frames and its `revision` event to the job's followers (follow_mu_ held).
  void publish_revision(const std::string& id, int revision, int patches_total, const std::vector<Frame>& frames,
                        const JobRecord& rec);
  void add_follower(const std::string& id, const std::shared_ptr<StreamSink>& sink);  ///< follow_mu_ held
  void persist(Live& live);  ///< live->mu held
  /// Encodes and stores the final frames of `revision` and the revision record; returns the frames.
  std::vector<Frame> store_result(const std::string& id, int revision, const MorphOutput& out, const nlohmann::json& trajectories);
  void remember_state(const std::string& id, std::shared_ptr<MorphState> st);
  std::shared_ptr<MorphState> recall_state(const std::string& id);

  Store& store_;
  MeshCache& meshes_;
  Metrics& metrics_;
  ServerConfig cfg_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::shared_ptr<Live>> queue_;
  std::map<std::string, std::shared_ptr<Live>> live_;  ///< queued and running jobs
  bool stopping_ = false;
  std::atomic<bool> shutdown_{false};  ///< stop() was called (read under live->mu)
  std::vector<std::thread> threads_;

  std::mutex states_mu_;
  std::deque<std::pair<std::string, std::shared_ptr<MorphState>>> states_;  ///< newest last
  std::mutex traj_mu_;  ///< one trajectory update at a time per server (revisions stay ordered)
  /// Follow streams of done jobs, by job id. Held while a finished job's replay is read and sent
  /// and while a revision is stored and published, so a follower gets every revision exactly once
  /// (taken after a Live::mu, never before).
  std::mutex follow_mu_;
  std::map<std::string, std::vector<std::weak_ptr<StreamSink>>> followers_;
};

}  // namespace polymorph::server
