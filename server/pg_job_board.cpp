#include "pg_job_board.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <iostream>

#include "pg_store.h"
#include "pg_stream_feed.h"
#include "polymorph/core/error.h"
#include "service_error.h"
#include "util.h"

namespace polymorph::server {

namespace {

constexpr const char* kJobsChannel = "polymorph_jobs";
constexpr const char* kFramesChannel = "polymorph_frames";

std::string dump(const nlohmann::json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }

std::string event_payload(const std::string& id, const char* event) { return dump({{"job", id}, {"event", event}}); }

std::string patches_text(const PatchFrameRecord& f) { return nlohmann::json(f.patches.empty() ? std::vector<int>{f.patch} : f.patches).dump(); }

/// Fence of every write of a run: the row is still this attempt's and still running.
constexpr const char* kFence = "id = $1 AND attempt = $2 AND state = 'running'";

}  // namespace

std::string default_node_id() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0 || !host[0]) std::snprintf(host, sizeof host, "node");
  return std::string(host) + ":" + std::to_string(::getpid());
}

class PgJobBoard::Lease final : public RunLease {
 public:
  Lease(std::string id, int attempt, std::weak_ptr<std::atomic<bool>> cancel, double valid_until_ms)
      : id(std::move(id)), attempt(attempt), valid_until_ms(valid_until_ms), cancel_(std::move(cancel)) {}
  bool lost() const override { return lost_.load(); }
  void lose() {
    lost_ = true;
    stop_run();
  }
  /// Sets the run's cancel flag, if the run is still there.
  void stop_run() {
    if (auto c = cancel_.lock()) *c = true;
  }

  const std::string id;
  const int attempt;
  double valid_until_ms;  ///< keeper thread only: no successful renewal after this = lost

 private:
  std::weak_ptr<std::atomic<bool>> cancel_;
  std::atomic<bool> lost_{false};
};

PgJobBoard::PgJobBoard(PgStore& store, const ServerConfig& cfg)
    : store_(store),
      node_id_(cfg.node_id.empty() ? default_node_id() : cfg.node_id),
      lease_s_(cfg.lease_s),
      max_attempts_(cfg.max_attempts),
      listener_(store.url(), {kJobsChannel, kFramesChannel},
                [this](const std::string& ch, const std::string& payload) { on_notify(ch, payload); },
                [this] { on_reconnect(); }) {}

PgJobBoard::~PgJobBoard() { stop(); }

void PgJobBoard::start(StreamHub& hub) {
  feed_ = std::make_unique<PgStreamFeed>(store_, hub);
  feed_->start();
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = false;
  }
  keeper_ = std::thread([this] { keeper_loop(); });
  listener_.start();
}

void PgJobBoard::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    ++work_signals_;
  }
  work_cv_.notify_all();
  keeper_cv_.notify_all();
  if (keeper_.joinable()) keeper_.join();
  listener_.stop();
  if (feed_) feed_->stop();
}

void PgJobBoard::interrupt() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    ++work_signals_;
  }
  work_cv_.notify_all();
}

// --- notifications ---

void PgJobBoard::on_notify(const std::string& channel, const std::string& payload) {
  const nlohmann::json n = nlohmann::json::parse(payload, nullptr, false);
  if (!n.is_object() || !n.contains("job") || !n["job"].is_string()) return;
  const std::string id = n["job"];
  if (channel == kJobsChannel) {
    const std::string event = n.value("event", "");
    if (event == "queued") {
      {
        std::lock_guard<std::mutex> lock(mu_);
        ++work_signals_;
      }
      work_cv_.notify_all();
    } else if (event == "cancel") {
      std::lock_guard<std::mutex> lock(mu_);
      for (auto& w : leases_)
        if (auto l = w.lock(); l && l->id == id) l->stop_run();  // the run ends canceled (finish is fenced)
    } else if (event == "progress") {
      if (feed_ && n.contains("progress")) feed_->progress(id, n.value("attempt", 0), n["progress"]);
      return;
    }
  }
  if (feed_) feed_->poke(id);
}

void PgJobBoard::on_reconnect() {
  // Notifications sent while the connection was down are gone: look at everything again.
  if (feed_) feed_->poke_all();
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++work_signals_;
  }
  work_cv_.notify_all();
}

// --- the queue ---

JobRecord PgJobBoard::submit(JobRecord rec, size_t max_queued, int max_per_client) {
  rec.state = JobState::kQueued;
  rec.created_at = rec.updated_at = now_rfc3339();
  store_.with([&](pg::Connection& c) {
    pg::Transaction t(c);
    // Submits take turns on one row: two nodes cannot both count 63 of 64 and both insert.
    t.exec("SELECT id FROM submit_guard WHERE id = 1 FOR UPDATE");
    pg::Result n = t.exec(R"(SELECT count(*) FILTER (WHERE state = 'queued'), count(*) FILTER (WHERE client = $1)
                             FROM jobs WHERE state IN ('queued', 'running'))",
                          pg::Params().add(rec.client));
    const long queued = static_cast<long>(n.i64(0, 0)), mine = static_cast<long>(n.i64(0, 1));
    if (queued >= static_cast<long>(max_queued))
      throw ServiceError(ServiceCode::kOverloaded, "the job queue is full (" + std::to_string(queued) + " jobs waiting)",
                         {{"retry_after_s", 10}});
    if (mine >= max_per_client)
      throw Error(ErrorCode::kLimitExceeded,
                  "client " + rec.client + " already has " + std::to_string(mine) + " jobs queued or running (limit " +
                      std::to_string(max_per_client) + ")",
                  {{"limit", "jobs_per_client"}, {"max", max_per_client}});
    t.exec(R"(INSERT INTO jobs (id, mesh_a, mesh_b, features, client, state, created_at, updated_at)
              VALUES ($1, $2, $3, $4, $5, 'queued', $6, $7))",
           pg::Params().add(rec.id).add(rec.mesh_a).add(rec.mesh_b).add(dump(rec.features)).add(rec.client).add(rec.created_at).add(rec.updated_at));
    t.exec("SELECT pg_notify($1, $2)", pg::Params().add(kJobsChannel).add(event_payload(rec.id, "queued")));
    t.commit();
  });
  return rec;
}

std::optional<JobRecord> PgJobBoard::claim() {
  std::optional<JobRecord> out;
  store_.with([&](pg::Connection& c) {
    pg::Transaction t(c);
    pg::Result r = t.exec(std::string(R"(
        WITH next AS MATERIALIZED (
          SELECT id AS next_id FROM jobs WHERE state = 'queued' AND run_after <= now()
          ORDER BY seq LIMIT 1 FOR UPDATE SKIP LOCKED)
        UPDATE jobs j SET state = 'running', owner = $1, attempt = j.attempt + 1,
          lease_until = now() + make_interval(secs => $2), stage = 'load', progress = 0, patches_done = 0,
          patches_total = -1, error = 'null', cancel_requested = false, updated_at = $3
        FROM next WHERE j.id = next.next_id
        RETURNING )") + PgStore::job_columns(),
                          pg::Params().add(node_id_).add(lease_s_).add(now_rfc3339()));
    if (r.rows() == 0) return;
    out = PgStore::job_row(r, 0);
    t.exec("SELECT pg_notify($1, $2)", pg::Params().add(kJobsChannel).add(event_payload(out->id, "claimed")));
    t.commit();
  });
  return out;
}

void PgJobBoard::wait_for_work(int ms) {
  std::unique_lock<std::mutex> lock(mu_);
  const uint64_t seen = work_signals_;
  work_cv_.wait_for(lock, std::chrono::milliseconds(ms), [&] { return stopping_ || work_signals_ != seen; });
}

bool PgJobBoard::database_up() { return store_.pool().up(); }

// Both feed /metrics, which must answer while the database is down (polymorphd_database_up 0):
// then they give nothing (no job gauges, no jobs waiting).
size_t PgJobBoard::queued() {
  size_t n = 0;
  try {
    store_.with([&](pg::Connection& c) { n = static_cast<size_t>(c.exec("SELECT count(*) FROM jobs WHERE state = 'queued'").i64(0, 0)); });
  } catch (const ServiceError& e) {
    if (e.code() != ServiceCode::kUnavailable) throw;
  }
  return n;
}

std::map<std::string, long> PgJobBoard::counts_by_state() {
  std::map<std::string, long> out = {{"queued", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"canceled", 0}};
  try {
    store_.with([&](pg::Connection& c) {
      pg::Result r = c.exec("SELECT state, count(*) FROM jobs GROUP BY state");
      for (int i = 0; i < r.rows(); ++i) out[r.str(i, 0)] = static_cast<long>(r.i64(i, 1));
    });
  } catch (const ServiceError& e) {
    if (e.code() != ServiceCode::kUnavailable) throw;
    out.clear();
  }
  return out;
}

// --- leases ---

std::shared_ptr<RunLease> PgJobBoard::hold(const JobRecord& claimed, std::weak_ptr<std::atomic<bool>> cancel) {
  auto l = std::make_shared<Lease>(claimed.id, claimed.attempts, std::move(cancel), steady_ms() + lease_s_ * 1000.0);
  std::lock_guard<std::mutex> lock(mu_);
  leases_.erase(std::remove_if(leases_.begin(), leases_.end(), [](const auto& w) { return w.expired(); }), leases_.end());
  leases_.push_back(l);
  return l;
}

void PgJobBoard::renew_all() {
  std::vector<std::shared_ptr<Lease>> held;
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& w : leases_)
      if (auto l = w.lock(); l && !l->lost()) held.push_back(std::move(l));
  }
  for (const auto& l : held) {
    const double sent = steady_ms();
    try {
      bool found = false, cancel = false;
      store_.with([&](pg::Connection& c) {
        pg::Result r = c.exec(std::string("UPDATE jobs SET lease_until = now() + make_interval(secs => $3) WHERE ") + kFence +
                                  " AND owner = $4 RETURNING cancel_requested",
                              pg::Params().add(l->id).add(l->attempt).add(lease_s_).add(node_id_));
        found = r.rows() > 0;
        cancel = found && r.boolean(0, 0);
      });
      if (!found) {
        std::cerr << "polymorphd: job " << l->id << " attempt " << l->attempt << ": lease lost (another run has it); stopping\n";
        l->lose();
        continue;
      }
      l->valid_until_ms = sent + lease_s_ * 1000.0;
      if (cancel) l->stop_run();
    } catch (const std::exception& e) {
      // Cannot tell: the run goes on until its lease would have run out without a renewal.
      if (steady_ms() > l->valid_until_ms) {
        std::cerr << "polymorphd: job " << l->id << ": no lease renewal for " << lease_s_ << " s (" << e.what() << "); stopping\n";
        l->lose();
      }
    }
  }
}

int PgJobBoard::sweep() {
  int moved = 0;
  store_.with([&](pg::Connection& c) {
    pg::Transaction t(c);
    pg::Result r = t.exec(R"(
        WITH expired AS MATERIALIZED (
          SELECT id FROM jobs WHERE state = 'running' AND (lease_until IS NULL OR lease_until < now())
          ORDER BY seq LIMIT 100 FOR UPDATE SKIP LOCKED)
        UPDATE jobs j SET
          state = CASE WHEN j.attempt >= $1::int THEN 'failed' ELSE 'queued' END,
          lease_until = NULL,
          run_after = now() + make_interval(secs => LEAST(60, power(2, GREATEST(j.attempt, 1) - 1))),
          stage = CASE WHEN j.attempt >= $1::int THEN j.stage ELSE '' END,
          progress = CASE WHEN j.attempt >= $1::int THEN j.progress ELSE 0 END,
          patches_done = CASE WHEN j.attempt >= $1::int THEN j.patches_done ELSE 0 END,
          error = CASE WHEN j.attempt < $1::int THEN 'null' ELSE json_build_object(
            'code', 'internal',
            'message', 'job ' || j.id || ' was interrupted ' || j.attempt || ' times (its node stopped renewing the lease; last on '
                       || COALESCE(j.owner, 'an unknown node') || '): giving up after --max-attempts ' || $1::int,
            'details', json_build_object('attempts', j.attempt, 'max_attempts', $1::int, 'node', j.owner))::text END,
          updated_at = $2
        FROM expired WHERE j.id = expired.id
        RETURNING j.id, j.state, j.attempt, COALESCE(j.owner, ''))",
                          pg::Params().add(max_attempts_).add(now_rfc3339()));
    for (int i = 0; i < r.rows(); ++i) {
      const bool failed = r.str(i, 1) == "failed";
      std::cerr << "polymorphd: job " << r.str(i, 0) << " attempt " << r.i32(i, 2) << " on " << r.str(i, 3)
                << ": lease expired; " << (failed ? "failed (max attempts)" : "back in the queue") << '\n';
      t.exec("SELECT pg_notify($1, $2)", pg::Params().add(kJobsChannel).add(event_payload(r.str(i, 0), failed ? "ended" : "queued")));
    }
    t.commit();
    moved = r.rows();
  });
  return moved;
}

void PgJobBoard::keeper_loop() {
  const double renew_every = lease_s_ * 1000.0 / 3;
  // Nodes sweep at slightly different rates, so they rarely collide (SKIP LOCKED copes anyway).
  const double sweep_every = renew_every * (0.9 + 0.2 * (std::hash<std::string>{}(node_id_) % 100) / 100.0);
  double next_renew = steady_ms() + renew_every, next_sweep = steady_ms() + sweep_every / 4;
  bool sweep_failed = false;
  std::unique_lock<std::mutex> lock(mu_);
  while (!stopping_) {
    keeper_cv_.wait_for(lock, std::chrono::milliseconds(200));
    if (stopping_) break;
    lock.unlock();
    const double now = steady_ms();
    if (now >= next_renew) {
      renew_all();
      next_renew = now + renew_every;
    }
    if (now >= next_sweep) {
      try {
        sweep();
        if (sweep_failed) std::cerr << "polymorphd: sweeper: database reachable again\n";
        sweep_failed = false;
      } catch (const std::exception& e) {
        if (!sweep_failed) std::cerr << "polymorphd: sweeper: " << e.what() << '\n';
        sweep_failed = true;
      }
      next_sweep = now + sweep_every;
    }
    lock.lock();
  }
}

// --- writes of a run (fenced) ---

bool PgJobBoard::save_progress(const JobRecord& rec) {
  bool ok = false;
  store_.with([&](pg::Connection& c) {
    pg::Result r = c.exec(std::string("WITH u AS (UPDATE jobs SET stage = $3, progress = $4, patches_total = $5, patches_done = $6, "
                                      "updated_at = $7 WHERE ") +
                              kFence + " RETURNING id) SELECT pg_notify($8, $9) FROM u",
                          pg::Params().add(rec.id).add(rec.attempts).add(rec.stage).add(rec.progress).add(rec.patches_total)
                              .add(rec.patches_done).add(rec.updated_at).add(kJobsChannel).add(event_payload(rec.id, "saved")));
    ok = r.rows() > 0;
  });
  return ok;
}

void PgJobBoard::notify_progress(const JobRecord& rec, const nlohmann::json& event) {
  store_.with([&](pg::Connection& c) {
    c.exec("SELECT pg_notify($1, $2)",
           pg::Params().add(kJobsChannel).add(dump({{"job", rec.id}, {"event", "progress"}, {"attempt", rec.attempts}, {"progress", event}})));
  });
}

bool PgJobBoard::add_preview(const JobRecord& rec, const PatchFrameRecord& f) {
  bool ok = false;
  store_.with([&](pg::Connection& c) {
    pg::Result r = c.exec(std::string("WITH s AS (UPDATE jobs SET frame_seq = frame_seq + 1 WHERE ") + kFence + R"( RETURNING frame_seq),
        i AS (INSERT INTO frames (job_id, seq, attempt, revision, patch, patches, sha256)
              SELECT $1, s.frame_seq, $2, 0, $3, $4, $5 FROM s RETURNING seq)
        SELECT pg_notify($6, json_build_object('job', $1::text, 'revision', 0, 'seq', i.seq)::text) FROM i)",
                          pg::Params().add(rec.id).add(rec.attempts).add(f.patch).add(patches_text(f)).add(f.sha256).add(kFramesChannel));
    ok = r.rows() > 0;
  });
  return ok;
}

namespace {

/// Inserts the frames of one revision with seqs last_seq - n + 1 .. last_seq.
void insert_frames(pg::Transaction& t, const std::string& id, int attempt, int revision, int64_t last_seq,
                   const std::vector<PatchFrameRecord>& frames) {
  int64_t seq = last_seq - static_cast<int64_t>(frames.size());
  for (const PatchFrameRecord& f : frames)
    t.exec("INSERT INTO frames (job_id, seq, attempt, revision, patch, patches, sha256) VALUES ($1, $2, $3, $4, $5, $6, $7)",
           pg::Params().add(id).add(static_cast<long>(++seq)).add(attempt).add(revision).add(f.patch).add(patches_text(f)).add(f.sha256));
  t.exec("SELECT pg_notify($1, $2)",
         pg::Params().add(kFramesChannel).add(dump({{"job", id}, {"revision", revision}, {"seq", last_seq}})));
}

void insert_revision(pg::Transaction& t, const RevisionRecord& r) {
  t.exec(R"(INSERT INTO revisions (job_id, revision, glb_sha256, drc_sha256, trajectories, created_at)
            VALUES ($1, $2, $3, $4, $5, $6))",
         pg::Params().add(r.job_id).add(r.revision).add(r.glb_sha256).add(r.drc_sha256).add(dump(r.trajectories)).add(r.created_at));
}

}  // namespace

bool PgJobBoard::complete(const JobRecord& done, const RevisionRecord& rev, const std::vector<PatchFrameRecord>& frames) {
  bool ok = false;
  store_.with([&](pg::Connection& c) {
    pg::Transaction t(c);
    pg::Result r = t.exec(std::string(R"(UPDATE jobs SET state = 'done', revision = $3, stage = $4, progress = $5,
        patches_total = $6, patches_done = $7, stats = $8, error = 'null', updated_at = $9, lease_until = NULL,
        frame_seq = frame_seq + $10 WHERE )") + kFence + " RETURNING frame_seq",
                          pg::Params().add(done.id).add(done.attempts).add(done.revision).add(done.stage).add(done.progress)
                              .add(done.patches_total).add(done.patches_done).add(dump(done.stats)).add(done.updated_at)
                              .add(static_cast<long>(frames.size())));
    if (r.rows() == 0) return;  // lost: the transaction rolls back
    insert_revision(t, rev);
    insert_frames(t, done.id, done.attempts, rev.revision, r.i64(0, 0), frames);
    t.exec("DELETE FROM frames WHERE job_id = $1 AND revision = 0", pg::Params().add(done.id));  // the previews are superseded
    t.exec("SELECT pg_notify($1, $2)", pg::Params().add(kJobsChannel).add(event_payload(done.id, "ended")));
    t.commit();
    ok = true;
  });
  return ok;
}

bool PgJobBoard::finish(const JobRecord& ended) {
  bool ok = false;
  const bool requeue = ended.state == JobState::kQueued;
  store_.with([&](pg::Connection& c) {
    pg::Transaction t(c);
    pg::Result r = t.exec(std::string(R"(UPDATE jobs SET state = $3, error = $4, stage = $5, progress = $6, patches_done = $7,
        patches_total = $8, updated_at = $9, lease_until = NULL, run_after = now() WHERE )") + kFence + " RETURNING id",
                          pg::Params().add(ended.id).add(ended.attempts).add(std::string(job_state_name(ended.state)))
                              .add(dump(ended.error)).add(ended.stage).add(ended.progress).add(ended.patches_done)
                              .add(ended.patches_total).add(ended.updated_at));
    if (r.rows() == 0) return;
    t.exec("SELECT pg_notify($1, $2)", pg::Params().add(kJobsChannel).add(event_payload(ended.id, requeue ? "queued" : "ended")));
    t.commit();
    ok = true;
  });
  return ok;
}

std::pair<JobBoard::CancelOutcome, JobRecord> PgJobBoard::cancel(const std::string& id, const nlohmann::json& error) {
  std::pair<CancelOutcome, JobRecord> out{CancelOutcome::kNotFound, {}};
  store_.with([&](pg::Connection& c) {
    pg::Transaction t(c);
    pg::Result r = t.exec(std::string("UPDATE jobs SET state = 'canceled', error = $2, updated_at = $3 WHERE id = $1 AND state = 'queued' RETURNING ") +
                              PgStore::job_columns(),
                          pg::Params().add(id).add(dump(error)).add(now_rfc3339()));
    if (r.rows() > 0) {
      out = {CancelOutcome::kCanceled, PgStore::job_row(r, 0)};
      t.exec("SELECT pg_notify($1, $2)", pg::Params().add(kJobsChannel).add(event_payload(id, "ended")));
    } else {
      r = t.exec(std::string("UPDATE jobs SET cancel_requested = true WHERE id = $1 AND state = 'running' RETURNING ") + PgStore::job_columns(),
                 pg::Params().add(id));
      if (r.rows() > 0) {
        out = {CancelOutcome::kRequested, PgStore::job_row(r, 0)};
        t.exec("SELECT pg_notify($1, $2)", pg::Params().add(kJobsChannel).add(event_payload(id, "cancel")));
      } else {
        r = t.exec(std::string("SELECT ") + PgStore::job_columns() + " FROM jobs WHERE id = $1", pg::Params().add(id));
        if (r.rows() > 0) out = {CancelOutcome::kEnded, PgStore::job_row(r, 0)};
      }
    }
    t.commit();
  });
  return out;
}

bool PgJobBoard::add_revision(const JobRecord& rec, const RevisionRecord& rev, const std::vector<PatchFrameRecord>& frames) {
  bool ok = false;
  store_.with([&](pg::Connection& c) {
    pg::Transaction t(c);
    pg::Result r = t.exec(R"(UPDATE jobs SET revision = $2, features = $3, stats = $4, updated_at = $5, frame_seq = frame_seq + $6
                             WHERE id = $1 AND state = 'done' AND revision = $2 - 1 RETURNING frame_seq, attempt)",
                          pg::Params().add(rec.id).add(rec.revision).add(dump(rec.features)).add(dump(rec.stats)).add(rec.updated_at)
                              .add(static_cast<long>(frames.size())));
    if (r.rows() == 0) return;  // another node stored this revision first
    insert_revision(t, rev);
    insert_frames(t, rec.id, r.i32(0, 1), rev.revision, r.i64(0, 0), frames);
    t.commit();
    ok = true;
  });
  return ok;
}

bool PgJobBoard::subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow) {
  return feed_ && feed_->subscribe(id, sink, follow);
}

}  // namespace polymorph::server
