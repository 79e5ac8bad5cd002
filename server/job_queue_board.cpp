// JobQueue on the shared queue of a PostgreSQL store (job_board.h; docs/ARCHITECTURE.md,
// "Scaling out"): the claim loop of the job workers and the writes of a run, each fenced on the
// run's attempt. The streams are not fed from here: every node's feed reads them from the
// database (pg_stream_feed.h), except a trajectory revision, which its node also hands to its
// own followers at once (the feed skips followers that have it).

#include <algorithm>
#include <iostream>
#include <thread>

#include "job_json.h"
#include "job_queue.h"
#include "polymorph/core/error.h"
#include "service_error.h"
#include "util.h"

namespace polymorph::server {

namespace {

bool unavailable(const ServiceError& e) { return e.code() == ServiceCode::kUnavailable; }

}  // namespace

void JobQueue::start_board() {
  board_->start(hub_);
  std::lock_guard<std::mutex> lock(mu_);
  stopping_ = false;
  shutdown_ = false;
  if (cfg_.role == "api") return;  // serves the API only: never claims
  workers_ = std::make_unique<WorkerPool>(cfg_.job_workers, static_cast<size_t>(cfg_.job_workers));
  for (int i = 0; i < cfg_.job_workers; ++i) workers_->try_submit([this] { claim_loop(); });
}

void JobQueue::claim_loop() {
  double backoff_ms = 0;
  while (!shutdown_.load()) {
    std::optional<JobRecord> rec;
    try {
      rec = board_->claim();
      if (backoff_ms > 0) std::cerr << "polymorphd: claiming jobs again\n";
      backoff_ms = 0;
    } catch (const std::exception& e) {
      // The database is gone: stop claiming, try again with backoff (0.25 s .. 5 s).
      if (backoff_ms == 0) std::cerr << "polymorphd: cannot claim jobs (" << e.what() << "); retrying with backoff\n";
      backoff_ms = std::clamp(backoff_ms * 2, 250.0, 5000.0);
      board_->wait_for_work(static_cast<int>(backoff_ms));
      continue;
    }
    if (!rec) {
      board_->wait_for_work(1000);  // a NOTIFY of a new job ends it early; the poll finds backoffs that ended
      continue;
    }
    auto job = std::make_shared<Job>(*rec);
    {
      std::lock_guard<std::mutex> lock(mu_);
      live_[job->id] = job;
      if (stopping_) job->cancel = true;  // claimed while the node stops: given back at once
    }
    try {
      run({job, *rec});
    } catch (const std::exception& e) {
      std::cerr << "polymorphd: job " << job->id << ": " << e.what() << '\n';
    }
    release(job);
  }
}

JobRecord JobQueue::cancel_board(const std::string& id) {
  auto [how, rec] = board_->cancel(id, error_body(Error(ErrorCode::kCanceled, "job " + id + " was canceled before it started")));
  switch (how) {
    case JobBoard::CancelOutcome::kNotFound:
      throw ServiceError(ServiceCode::kNotFound, "job " + id + " not found", {{"job", id}});
    case JobBoard::CancelOutcome::kEnded:
      throw ServiceError(ServiceCode::kConflict, "job " + id + " has already ended (" + std::string(job_state_name(rec.state)) + ")",
                         {{"job", id}, {"state", std::string(job_state_name(rec.state))}});
    case JobBoard::CancelOutcome::kRequested: {
      // Running here: stop it now (a run elsewhere hears of it through NOTIFY or its next renewal).
      std::lock_guard<std::mutex> lock(mu_);
      if (auto it = live_.find(id); it != live_.end()) it->second->cancel = true;
      break;
    }
    case JobBoard::CancelOutcome::kCanceled:
      break;
  }
  return rec;
}

void JobQueue::lose(Job& job) {
  if (!job.cancel.exchange(true))
    std::cerr << "polymorphd: job " << job.id << ": another run owns it now; this one stops and writes nothing more\n";
}

void JobQueue::save_running(Job& job, const JobRecord& rec) {
  if (!board_) return store_.put_job(rec);
  if (job.lease && job.lease->lost()) return;
  try {
    if (!board_->save_progress(rec)) lose(job);
  } catch (const ServiceError& e) {
    if (!unavailable(e)) throw;  // the database is down: the run goes on, its next save catches up
  }
}

void JobQueue::notify_running(Job& job, const JobRecord& rec, const nlohmann::json& event) {
  if (!board_) return hub_.update(rec, event);
  if (job.lease && job.lease->lost()) return;
  try {
    board_->notify_progress(rec, event);
  } catch (const ServiceError& e) {
    if (!unavailable(e)) throw;
  }
}

void JobQueue::add_preview(Job& job, const PatchFrameRecord& frame) {
  if (job.lease && job.lease->lost()) return;
  try {
    if (!board_->add_preview(snapshot(job), frame)) lose(job);
  } catch (const ServiceError& e) {
    if (!unavailable(e)) throw;  // a preview less; the final frames have everything
  }
}

void JobQueue::complete_board(Job& job, MorphOutput& out, const RunClock& clock) {
  const int rev = 1;
  EncodedResult result = encode_result(job.id, rev, out, nullptr);
  JobRecord done = snapshot(job);
  metrics_.observe_stage(done.stage, steady_ms() - clock.stage_started);
  done.state = JobState::kDone;
  done.revision = rev;
  done.progress = 1.0;
  done.patches_total = out.patches_total;
  done.patches_done = out.patches_total;
  done.stats = out.stats.is_object() ? out.stats : nlohmann::json::object();
  done.updated_at = now_rfc3339();
  // One transaction fenced on this attempt: a run that lost the job (paused past its lease)
  // cannot add a second result (revisions are unique on (job, revision) too).
  if ((job.lease && job.lease->lost()) || !board_->complete(done, result.revision, result.records)) {
    std::cerr << "polymorphd: job " << job.id << " attempt " << done.attempts << ": finished, but another run owns the job; result dropped\n";
    return;
  }
  remember_state(job.id, out.state);
  std::lock_guard<std::mutex> lock(mu_);
  job.rec = std::move(done);
}

void JobQueue::end_board(Job& job, JobState state, nlohmann::json error) {
  JobRecord rec;
  {
    std::lock_guard<std::mutex> lock(mu_);
    JobRecord& r = job.rec;
    r.state = state;
    if (state == JobState::kQueued) {  // the node stops: given back to the queue
      r.stage.clear();
      r.progress = 0;
      r.patches_done = 0;
    } else {
      r.error = std::move(error);
    }
    r.updated_at = now_rfc3339();
    rec = r;
  }
  if ((job.lease && job.lease->lost()) || !board_->finish(rec))
    std::cerr << "polymorphd: job " << job.id << " attempt " << rec.attempts << ": ended (" << job_state_name(state)
              << "), but another run owns the job; nothing written\n";
}

bool JobQueue::store_revision_board(const JobRecord& rec, const EncodedResult& result) {
  return board_->add_revision(rec, result.revision, result.records);
}

void JobQueue::test_frame_delay(const Job& job) const {
  // Tests only (--test-frame-delay-ms): keeps a run going long enough to be killed mid-run.
  const double until = steady_ms() + cfg_.test_frame_delay_ms;
  while (!job.cancel.load() && steady_ms() < until) std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

}  // namespace polymorph::server
