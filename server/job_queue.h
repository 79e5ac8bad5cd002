#pragma once
// Morph jobs: a bounded queue run on a pool of job workers, cancellation into the engine,
// persistence through the Store (claim, progress, results) and recovery after a restart, and
// trajectory revisions of done jobs. What the streams get goes to the StreamHub.
//
// One mutex guards the queue's memory (queued and running jobs, kept engine states) and
// nothing else happens under it: records are copied under the lock and then stored, and the
// Store is written before the memory shows a job done.
//
// With a PostgreSQL store (store.job_board() not null) the queue is the database's, shared by
// every node: workers claim jobs from the board, hold a lease while they run them, and every
// write of a run is fenced; the streams are fed from the database (job_queue_board.cpp,
// job_board.h).

#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "config.h"
#include "engine_bridge.h"
#include "job_board.h"
#include "mesh_cache.h"
#include "metrics.h"
#include "store.h"
#include "stream_hub.h"
#include "worker_pool.h"

namespace polymorph::server {

/// A job's stored replay: its record and the frames of `revision` (-1: the job's newest
/// revision, previews of the current run while it has none); nullopt when the job is unknown.
std::optional<FinishedReplay> read_replay(Store& store, const std::string& id, int revision = -1);

class JobQueue {
 public:
  JobQueue(Store& store, MeshCache& meshes, Metrics& metrics, const ServerConfig& cfg, StreamHub& hub);
  ~JobQueue();

  /// Re-queues jobs left running by a previous process, queues waiting ones, starts workers.
  void start();
  /// Cancels running jobs (they go back to queued in the store) and joins the workers.
  void stop();

  /// Queues a new job (record filled by the caller: id, meshes, features, client).
  /// \throw ServiceError kOverloaded (queue full), Error kLimitExceeded (per-client limit; details.limit).
  JobRecord submit(JobRecord rec);
  std::optional<JobRecord> get(const std::string& id);
  /// Cancels a queued job at once, flags a running one. \throw ServiceError kNotFound, kConflict.
  JobRecord cancel(const std::string& id);
  /// The stored replay of a job (its newest revision's frames); nullopt when it does not exist.
  std::optional<FinishedReplay> stored_replay(const std::string& id);
  /// New trajectories for a done job: a new revision, stored and sent to the job's follow
  /// streams. Runs on the calling thread, one update at a time (revisions stay ordered).
  /// \throw ServiceError kNotFound, kConflict (not done); engine errors.
  JobRecord update_trajectories(const std::string& id, const nlohmann::json& body);

  size_t waiting() const;
  std::map<std::string, long> counts_by_state();

 private:
  struct Job {
    explicit Job(JobRecord r) : id(r.id), rec(std::move(r)) {}
    const std::string id;
    JobRecord rec;  ///< under mu_
    std::atomic<bool> cancel{false};
    std::shared_ptr<RunLease> lease;  ///< PostgreSQL: held while the job runs here
  };
  /// The worker side of a run: stage timing for the metrics and the progress event rate.
  struct RunClock {
    double stage_started = 0;
    double last_event_ms = 0;
  };
  struct Claimed {
    std::shared_ptr<Job> job;
    JobRecord rec;  ///< as claimed: running, a new attempt
  };
  /// A result's blobs put, its frames and records made (not yet stored).
  struct EncodedResult {
    std::vector<StreamFrame> frames;
    std::vector<PatchFrameRecord> records;
    RevisionRecord revision;
  };
  /// Waits for the trajectory update before it and holds the turn while alive.
  class TrajectoryTurn;

  void run_next();  ///< a worker task: claims the oldest queued job and runs it
  std::optional<Claimed> claim();
  void run(const Claimed& claimed);
  MorphCallbacks run_callbacks(const std::shared_ptr<Job>& job, RunClock& clock);
  void attach_uploads(MorphCallbacks& cb, const MeshEntry& a, const MeshEntry& b);
  void complete(Job& job, MorphOutput& out, const RunClock& clock);
  void end_with_error(Job& job, const Error& e);
  void end_failed(Job& job, nlohmann::json error);
  /// Drops an ended job from memory (a job re-queued by stop() stays).
  void release(const std::shared_ptr<Job>& job);
  /// Applies `change` to the job's record under the lock and stamps updated_at; the copy.
  template <class Change>
  JobRecord edit(Job& job, Change&& change);
  JobRecord snapshot(const Job& job);
  /// Encodes and stores the final frames of `revision` and the revision record; returns the frames.
  std::vector<StreamFrame> store_result(const std::string& id, int revision, const MorphOutput& out, const nlohmann::json& trajectories);
  EncodedResult encode_result(const std::string& id, int revision, const MorphOutput& out, const nlohmann::json& trajectories);

  // The shared queue (job_queue_board.cpp): board_ is not null.
  void start_board();
  void claim_loop();
  JobRecord cancel_board(const std::string& id);
  /// A fenced write failed: the run has lost the job and stops.
  void lose(Job& job);
  /// The run's record is saved (stage changes, patch counts); progress events go to the streams.
  void save_running(Job& job, const JobRecord& rec);
  void notify_running(Job& job, const JobRecord& rec, const nlohmann::json& event);
  void add_preview(Job& job, const PatchFrameRecord& frame);
  void complete_board(Job& job, MorphOutput& out, const RunClock& clock);
  void end_board(Job& job, JobState state, nlohmann::json error);
  /// Stores a trajectory revision unless another node stored one first (false).
  bool store_revision_board(const JobRecord& rec, const EncodedResult& result);
  /// test_frame_delay_ms before a frame (tests only), cut short by a cancel.
  void test_frame_delay(const Job& job) const;
  void remember_state(const std::string& id, std::shared_ptr<MorphState> st);
  std::shared_ptr<MorphState> recall_state(const std::string& id);
  std::shared_ptr<MorphState> recompute_state(const JobRecord& rec);

  Store& store_;
  MeshCache& meshes_;
  Metrics& metrics_;
  ServerConfig cfg_;
  StreamHub& hub_;
  JobBoard* const board_;  ///< null: the queue is this process's (SQLite)

  mutable std::mutex mu_;
  std::deque<std::shared_ptr<Job>> queue_;
  std::map<std::string, std::shared_ptr<Job>> live_;  ///< queued and running jobs
  size_t submitting_ = 0;                              ///< in live_, being stored, not yet in queue_
  bool stopping_ = false;
  std::atomic<bool> shutdown_{false};  ///< stop() was called
  std::unique_ptr<WorkerPool> workers_;
  std::deque<std::pair<std::string, std::shared_ptr<MorphState>>> states_;  ///< newest last
  bool trajectory_busy_ = false;
  std::condition_variable trajectory_cv_;
};

}  // namespace polymorph::server
