#pragma once
// The job board on PostgreSQL (job_board.h; docs/ARCHITECTURE.md, "Scaling out"):
// - claim: the oldest queued job past its backoff, FOR UPDATE SKIP LOCKED in a materialized
//   CTE, set running with owner, attempt + 1 and lease_until;
// - leases: a keeper thread renews the leases of this node's runs every lease / 3, fenced on
//   (id, attempt, state = 'running'); a renewal that changes no row, or no renewal for a whole
//   lease, means the run has lost the job: its cancel flag is set and it writes nothing more;
// - sweeper: on every node, running jobs whose lease ran out go back to the queue with backoff,
//   or fail after --max-attempts;
// - every write of a run and the completion are fenced the same way (one transaction each);
// - NOTIFY polymorph_jobs {job, event} and polymorph_frames {job, revision, seq}; one LISTEN
//   connection per node (pg_listen.h) wakes the claimers, delivers cancels at once and feeds
//   the streams (pg_stream_feed.h), which also poll.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "config.h"
#include "job_board.h"
#include "pg_listen.h"

namespace polymorph::server {

class PgStore;
class PgStreamFeed;

class PgJobBoard final : public JobBoard {
 public:
  PgJobBoard(PgStore& store, const ServerConfig& cfg);
  ~PgJobBoard() override;

  const std::string& node_id() const override { return node_id_; }
  void start(StreamHub& hub) override;
  void stop() override;
  void interrupt() override;

  JobRecord submit(JobRecord rec, size_t max_queued, int max_per_client) override;
  std::optional<JobRecord> claim() override;
  void wait_for_work(int ms) override;
  std::shared_ptr<RunLease> hold(const JobRecord& claimed, std::weak_ptr<std::atomic<bool>> cancel) override;

  bool save_progress(const JobRecord& rec) override;
  void notify_progress(const JobRecord& rec, const nlohmann::json& event) override;
  bool add_preview(const JobRecord& rec, const PatchFrameRecord& frame) override;
  bool complete(const JobRecord& done, const RevisionRecord& rev, const std::vector<PatchFrameRecord>& frames) override;
  bool finish(const JobRecord& ended) override;

  std::pair<CancelOutcome, JobRecord> cancel(const std::string& id, const nlohmann::json& error) override;
  bool add_revision(const JobRecord& rec, const RevisionRecord& r, const std::vector<PatchFrameRecord>& frames) override;

  size_t queued() override;
  bool database_up() override;
  std::map<std::string, long> counts_by_state() override;
  bool subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow) override;

  /// Returns expired leases to the queue (backoff 2^(attempt-1) s, at most 60 s) or fails
  /// the jobs that have had max_attempts runs; the number of jobs moved. Every node runs it.
  int sweep();

 private:
  class Lease;
  void keeper_loop();
  void renew_all();
  void on_notify(const std::string& channel, const std::string& payload);
  void on_reconnect();

  PgStore& store_;
  const std::string node_id_;
  const int lease_s_;
  const int max_attempts_;
  pg::Listener listener_;
  std::unique_ptr<PgStreamFeed> feed_;

  std::mutex mu_;
  std::condition_variable work_cv_, keeper_cv_;
  uint64_t work_signals_ = 0;  ///< bumped by each "queued" notification and by interrupt()
  bool stopping_ = false;
  std::vector<std::weak_ptr<Lease>> leases_;
  std::thread keeper_;
};

/// The default node id: host name and process id ("build-7:4121").
std::string default_node_id();

}  // namespace polymorph::server
