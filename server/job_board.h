#pragma once
// The job queue shared by several polymorphd nodes (docs/ARCHITECTURE.md, "Scaling out"). With
// a PostgreSQL store JobQueue keeps no queue of its own: it claims jobs from the board, holds a
// lease on each while it runs, and every write of a run is fenced on (job, attempt, running), so
// a node that lost a job (killed, stalled past its lease, cut off from the database) can write
// nothing more of it. The streams of every job are fed from the database on every node.

#include <atomic>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "store.h"

namespace polymorph::server {

class StreamHub;
class StreamSink;

/// The lease of a job this node runs, renewed in the background while the object lives.
class RunLease {
 public:
  virtual ~RunLease() = default;
  /// The run no longer owns the job (the lease ran out and another run may have it): it must
  /// stop and write nothing.
  virtual bool lost() const = 0;
};

class JobBoard {
 public:
  virtual ~JobBoard() = default;
  virtual const std::string& node_id() const = 0;

  /// Starts the node's background work (the LISTEN connection, lease renewals, the sweeper of
  /// expired leases, the streams of `hub` fed from the database). `hub` outlives stop().
  virtual void start(StreamHub& hub) = 0;
  /// Stops it; call after the job workers are joined.
  virtual void stop() = 0;
  /// Ends every wait_for_work at once (the node stops).
  virtual void interrupt() = 0;

  /// Stores a new queued job. The queue bound and the client's queued + running jobs are
  /// counted in the database. \throw ServiceError kOverloaded, Error kLimitExceeded (as JobQueue).
  virtual JobRecord submit(JobRecord rec, size_t max_queued, int max_per_client) = 0;
  /// The oldest queued job whose backoff has passed, now running on this node (attempt + 1,
  /// leased); nullopt when there is none.
  virtual std::optional<JobRecord> claim() = 0;
  /// Waits for a new job (NOTIFY) or `ms`, whichever comes first.
  virtual void wait_for_work(int ms) = 0;
  /// Renews the claimed job's lease until the lease object goes; sets `cancel` (while it
  /// lives) when a renewal finds the run has lost the job or a cancel was requested.
  virtual std::shared_ptr<RunLease> hold(const JobRecord& claimed, std::weak_ptr<std::atomic<bool>> cancel) = 0;

  // Writes of a run (rec.id, rec.attempts), each fenced: false when nothing was written
  // because the run has lost the job.
  /// stage, progress, patch counts.
  virtual bool save_progress(const JobRecord& rec) = 0;
  /// A progress event for the job's streams on every node (NOTIFY; may be lost).
  virtual void notify_progress(const JobRecord& rec, const nlohmann::json& event) = 0;
  /// A preview frame (revision 0) of this attempt.
  virtual bool add_preview(const JobRecord& rec, const PatchFrameRecord& frame) = 0;
  /// The done record, its first revision and the revision's frames, in one transaction.
  virtual bool complete(const JobRecord& done, const RevisionRecord& rev, const std::vector<PatchFrameRecord>& frames) = 0;
  /// The run ends: failed, canceled, or queued (given back when the node stops).
  virtual bool finish(const JobRecord& ended) = 0;

  enum class CancelOutcome { kNotFound, kCanceled, kRequested, kEnded };
  /// A queued job is canceled at once (with `error`); a running one is asked to stop (its node
  /// sees it through NOTIFY or its next renewal); an ended one is left as it is.
  virtual std::pair<CancelOutcome, JobRecord> cancel(const std::string& id, const nlohmann::json& error) = 0;
  /// A trajectory revision of a done job, fenced on the job still being at rec.revision - 1:
  /// false when another node stored that revision first.
  virtual bool add_revision(const JobRecord& rec, const RevisionRecord& r, const std::vector<PatchFrameRecord>& frames) = 0;

  virtual size_t queued() = 0;
  /// The last use of the database worked.
  virtual bool database_up() = 0;
  virtual std::map<std::string, long> counts_by_state() = 0;

  /// JobManager::subscribe for this node's streams (any job, run on any node).
  virtual bool subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow) = 0;
};

}  // namespace polymorph::server
