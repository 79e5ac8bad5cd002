#include "job_queue.h"

#include <algorithm>
#include <exception>
#include <iostream>
#include <limits>
#include <tuple>

#include "job_json.h"
#include "polymorph/core/error.h"
#include "service_error.h"
#include "util.h"

namespace polymorph::server {

namespace {

/// Share of the whole job per engine stage, in pipeline order.
const std::vector<std::pair<std::string, double>>& stage_weights() {
  static const std::vector<std::pair<std::string, double>> w = {
      {"load", 0.02}, {"decompose", 0.18}, {"map", 0.22}, {"align", 0.03}, {"overlay", 0.35}, {"trajectories", 0.1}, {"export", 0.1}};
  return w;
}

double job_fraction(const std::string& stage, double f) {
  double before = 0;
  for (const auto& [name, w] : stage_weights()) {
    if (name == stage) return std::clamp(before + w * std::clamp(f, 0.0, 1.0), 0.0, 1.0);
    before += w;
  }
  return -1;  // unknown stage: keep the previous overall value
}

nlohmann::json progress_event(const std::string& stage, double f, double job_progress) {
  return {{"type", "progress"}, {"stage", stage}, {"progress", std::clamp(f, 0.0, 1.0)}, {"job_progress", job_progress}};
}

}  // namespace

class JobQueue::TrajectoryTurn {
 public:
  explicit TrajectoryTurn(JobQueue& q) : q_(q) {
    std::unique_lock<std::mutex> lock(q_.mu_);
    q_.trajectory_cv_.wait(lock, [&] { return !q_.trajectory_busy_; });
    q_.trajectory_busy_ = true;
  }
  ~TrajectoryTurn() {
    {
      std::lock_guard<std::mutex> lock(q_.mu_);
      q_.trajectory_busy_ = false;
    }
    q_.trajectory_cv_.notify_one();
  }
  TrajectoryTurn(const TrajectoryTurn&) = delete;
  TrajectoryTurn& operator=(const TrajectoryTurn&) = delete;

 private:
  JobQueue& q_;
};

JobQueue::JobQueue(Store& store, MeshCache& meshes, Metrics& metrics, const ServerConfig& cfg, StreamHub& hub)
    : store_(store), meshes_(meshes), metrics_(metrics), cfg_(cfg), hub_(hub), board_(store.job_board()) {}

JobQueue::~JobQueue() { stop(); }

// --- the queue ---

void JobQueue::start() {
  if (board_) return start_board();
  // A job left running was interrupted (crash, kill -9): it runs again from the start.
  for (JobRecord j : store_.jobs_in_state(JobState::kRunning)) {
    j.state = JobState::kQueued;
    j.stage.clear();
    j.progress = 0;
    j.patches_done = 0;
    j.updated_at = now_rfc3339();
    store_.put_job(j);
  }
  std::vector<JobRecord> waiting = store_.jobs_in_state(JobState::kQueued);
  for (const JobRecord& j : waiting) hub_.open(j);
  std::lock_guard<std::mutex> lock(mu_);
  for (JobRecord& j : waiting) {
    auto job = std::make_shared<Job>(std::move(j));
    live_[job->id] = job;
    queue_.push_back(job);
  }
  stopping_ = false;
  shutdown_ = false;
  // One task per queued job; each claims the oldest one when it runs.
  workers_ = std::make_unique<WorkerPool>(cfg_.job_workers, std::numeric_limits<size_t>::max());
  for (size_t i = 0; i < queue_.size(); ++i) workers_->try_submit([this] { run_next(); });
}

void JobQueue::stop() {
  std::unique_ptr<WorkerPool> workers;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    shutdown_ = true;
    for (auto& [id, job] : live_) job->cancel = true;
    workers = std::move(workers_);
  }
  if (board_) board_->interrupt();  // claimers waiting for work return
  if (workers) workers->stop();  // the running jobs see `cancel` and end
  if (board_) board_->stop();
}

JobRecord JobQueue::submit(JobRecord rec) {
  if (board_) return board_->submit(std::move(rec), cfg_.max_queued_jobs, cfg_.max_jobs_per_client);
  auto job = std::make_shared<Job>(rec);
  {
    std::lock_guard<std::mutex> lock(mu_);
    const size_t queued = queue_.size() + submitting_;
    if (queued >= cfg_.max_queued_jobs)
      throw ServiceError(ServiceCode::kOverloaded, "the job queue is full (" + std::to_string(queued) + " jobs waiting)",
                  {{"retry_after_s", 10}});
    long mine = 0;
    for (auto& [id, j] : live_)
      if (j->rec.client == rec.client) ++mine;  // client never changes after creation
    if (mine >= cfg_.max_jobs_per_client)
      throw Error(ErrorCode::kLimitExceeded,
                  "client " + rec.client + " already has " + std::to_string(mine) + " jobs queued or running (limit " +
                      std::to_string(cfg_.max_jobs_per_client) + ")",
                  {{"limit", "jobs_per_client"}, {"max", cfg_.max_jobs_per_client}});
    rec.state = JobState::kQueued;
    rec.created_at = rec.updated_at = now_rfc3339();
    job->rec = rec;
    live_[rec.id] = job;  // counts for the limits while it is stored
    ++submitting_;
  }
  try {
    store_.put_job(rec);
  } catch (...) {
    std::lock_guard<std::mutex> lock(mu_);
    --submitting_;
    live_.erase(rec.id);
    throw;
  }
  hub_.open(rec);
  std::lock_guard<std::mutex> lock(mu_);
  --submitting_;
  if (job->rec.state == JobState::kQueued) {
    queue_.push_back(job);
    if (workers_) workers_->try_submit([this] { run_next(); });
  }
  return rec;
}

std::optional<JobRecord> JobQueue::get(const std::string& id) {
  if (board_) return store_.get_job(id);  // the record every node sees
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(id);
    if (it != live_.end()) return it->second->rec;
  }
  return store_.get_job(id);
}

JobRecord JobQueue::cancel(const std::string& id) {
  if (board_) return cancel_board(id);
  std::shared_ptr<Job> job;
  bool was_queued = false;
  JobRecord rec;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(id);
    if (it != live_.end()) {
      job = it->second;
      was_queued = job->rec.state == JobState::kQueued;
      if (was_queued) {
        queue_.erase(std::remove(queue_.begin(), queue_.end(), job), queue_.end());
        job->rec.state = JobState::kCanceled;
        job->rec.error = error_body(Error(ErrorCode::kCanceled, "job " + id + " was canceled before it started"));
        job->rec.updated_at = now_rfc3339();
      } else {
        job->cancel = true;
      }
      rec = job->rec;
    }
  }
  if (!job) {
    auto stored = store_.get_job(id);
    if (!stored) throw ServiceError(ServiceCode::kNotFound, "job " + id + " not found", {{"job", id}});
    throw ServiceError(ServiceCode::kConflict, "job " + id + " has already ended (" + std::string(job_state_name(stored->state)) + ")",
                {{"job", id}, {"state", std::string(job_state_name(stored->state))}});
  }
  if (was_queued) {
    // The job is canceled in memory already: its stream closes and it stops counting against its
    // client even when the record cannot be written (the error still reaches the caller).
    std::exception_ptr store_error;
    try {
      store_.put_job(rec);
    } catch (...) {
      store_error = std::current_exception();
    }
    hub_.close(rec, final_event(rec), false);
    release(job);
    if (store_error) std::rethrow_exception(store_error);
  }
  return rec;
}

size_t JobQueue::waiting() const {
  if (board_) return board_->queued();
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size();
}

std::map<std::string, long> JobQueue::counts_by_state() {
  if (board_) return board_->counts_by_state();
  std::map<std::string, long> out = {{"queued", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"canceled", 0}};
  for (const JobRecord& j : store_.list_jobs()) ++out[std::string(job_state_name(j.state))];
  return out;
}

std::optional<FinishedReplay> JobQueue::stored_replay(const std::string& id) { return read_replay(store_, id); }

std::optional<FinishedReplay> read_replay(Store& store, const std::string& id, int revision) {
  auto rec = store.get_job(id);
  if (!rec) return std::nullopt;
  FinishedReplay r;
  r.revision = revision >= 0 ? revision : rec->revision;
  int total = rec->patches_total;
  for (PatchFrameRecord& p : store.patch_frames(id, r.revision)) {
    auto bytes = store.get_blob(p.sha256);
    if (!bytes || p.patch < 0 || p.patches.empty()) continue;
    total = std::max(total, p.patches.back() + 1);
    r.frames.push_back({std::move(p.patches), std::make_shared<const std::string>(std::move(*bytes))});
  }
  r.patches_total = std::max(total, 1);
  r.job = std::move(*rec);
  return r;
}

// --- a run ---

template <class Change>
JobRecord JobQueue::edit(Job& job, Change&& change) {
  std::lock_guard<std::mutex> lock(mu_);
  change(job.rec);
  job.rec.updated_at = now_rfc3339();
  return job.rec;
}

JobRecord JobQueue::snapshot(const Job& job) {
  std::lock_guard<std::mutex> lock(mu_);
  return job.rec;
}

void JobQueue::run_next() {
  auto claimed = claim();
  if (!claimed) return;
  // A store write that fails while the job starts or while its failure is recorded (a full disk)
  // must not end the worker thread, nor leave the job counted against its client.
  try {
    run(*claimed);
  } catch (const std::exception& e) {
    std::cerr << "polymorphd: job " << claimed->job->id << ": " << e.what() << '\n';
  }
  release(claimed->job);
}

std::optional<JobQueue::Claimed> JobQueue::claim() {
  std::lock_guard<std::mutex> lock(mu_);
  while (!stopping_ && !queue_.empty()) {
    auto job = queue_.front();
    queue_.pop_front();
    if (job->rec.state != JobState::kQueued) continue;
    JobRecord& r = job->rec;
    r.state = JobState::kRunning;
    r.attempts += 1;
    r.stage = "load";
    r.progress = 0;
    r.patches_done = 0;
    r.patches_total = -1;
    r.error = nullptr;
    r.updated_at = now_rfc3339();
    return Claimed{job, r};
  }
  return std::nullopt;
}

void JobQueue::release(const std::shared_ptr<Job>& job) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = live_.find(job->id);
  if (it != live_.end() && it->second == job && (board_ || job->rec.state != JobState::kQueued)) live_.erase(it);
}

void JobQueue::run(const Claimed& claimed) {
  Job& job = *claimed.job;
  RunClock clock;
  clock.stage_started = steady_ms();
  if (board_) {
    // Claimed in the database already. The lease may set `cancel` while the job lives.
    job.lease = board_->hold(claimed.rec, std::shared_ptr<std::atomic<bool>>(claimed.job, &job.cancel));
  } else {
    store_.put_job(claimed.rec);
    hub_.restart(claimed.rec, progress_event("load", 0.0, 0.0));
  }
  try {
    if (!board_) store_.delete_patch_frames(job.id, 0);
    auto a = meshes_.get(claimed.rec.mesh_a);
    auto b = meshes_.get(claimed.rec.mesh_b);
    MorphCallbacks cb = run_callbacks(claimed.job, clock);
    attach_uploads(cb, *a, *b);
    MorphOutput out = morph(a->loaded.mesh, b->loaded.mesh, claimed.rec.features, cb);
    complete(job, out, clock);
  } catch (const Error& e) {
    end_with_error(job, e);
  } catch (const ServiceError& e) {
    if (board_ && e.code() == ServiceCode::kUnavailable) {
      // Not the job's fault: it stays running until its lease runs out, then any node runs it again.
      std::cerr << "polymorphd: job " << job.id << ": " << e.what() << "; it runs again when its lease has run out\n";
      return;
    }
    end_failed(job, error_body(e));  // a mesh that has gone from the store
  } catch (const std::exception& e) {
    end_failed(job, error_body(Error(ErrorCode::kInternal, std::string("internal error: ") + e.what())));
  }
}

// A glTF upload's embedded base color texture travels with the job (kept or cross-faded, as
// `polymorph morph` does with the same file): the engine gets the upload's bytes and format.
void JobQueue::attach_uploads(MorphCallbacks& cb, const MeshEntry& a, const MeshEntry& b) {
  for (auto [entry, bytes, format] : {std::tuple{&a, &cb.upload_a, &cb.format_a}, std::tuple{&b, &cb.upload_b, &cb.format_b}}) {
    if (entry->record.format != "glb" && entry->record.format != "gltf") continue;
    *bytes = store_.get_blob(entry->record.sha256).value_or("");
    *format = entry->record.format;
  }
}

MorphCallbacks JobQueue::run_callbacks(const std::shared_ptr<Job>& job, RunClock& clock) {
  MorphCallbacks cb;
  cb.cancel = &job->cancel;
  cb.batch_points = cfg_.stream_batch_points;
  cb.align = cfg_.align;
  cb.engine_threads = cfg_.engine_threads;
  cb.on_progress = [this, job, &clock](const std::string& stage, double f) {
    const double now = steady_ms();
    std::string previous;
    std::optional<JobRecord> rec;
    const bool send = f >= 1.0 || now - clock.last_event_ms >= 50;
    {
      std::lock_guard<std::mutex> lock(mu_);
      previous = job->rec.stage;
      if (stage != previous) {
        job->rec.stage = stage;
        job->rec.updated_at = now_rfc3339();
      }
      const double jf = job_fraction(stage, f);
      if (jf >= 0) job->rec.progress = std::max(job->rec.progress, jf);
      if (stage != previous || send) rec = job->rec;
    }
    if (!rec) return;
    if (stage != previous) {
      metrics_.observe_stage(previous, now - clock.stage_started);
      clock.stage_started = now;
      save_running(*job, *rec);
    }
    clock.last_event_ms = now;
    notify_running(*job, *rec, progress_event(stage, f, rec->progress));
  };
  cb.on_patch_done = [this, job](int done, int total) {
    JobRecord rec = edit(*job, [&](JobRecord& r) {
      r.patches_total = total;
      r.patches_done = done;
    });
    save_running(*job, rec);
    if (!board_) hub_.update(rec);
  };
  // A batch of finished patches (a preview: straight trajectories): stored for late
  // subscribers and for a restart while the job runs, then sent.
  cb.on_frame = [this, job, id = job->id](const std::vector<int>& patches, int total, std::string payload) {
    if (patches.empty() || total <= 0 || patches.front() < 0 || patches.back() >= total)
      throw Error(ErrorCode::kInternal, "engine reported a frame of " + std::to_string(patches.size()) + " patches of " + std::to_string(total));
    if (cfg_.test_frame_delay_ms > 0) test_frame_delay(*job);
    StreamFrame f{patches, std::make_shared<const std::string>(encode_frame(patches.front(), total, 0, payload))};
    if (board_) return add_preview(*job, {patches.front(), store_.put_blob(*f.bytes), patches});
    store_.put_patch_frame(id, 0, {patches.front(), store_.put_blob(*f.bytes), patches});
    hub_.publish_preview(id, std::move(f), total);
  };
  return cb;
}

void JobQueue::complete(Job& job, MorphOutput& out, const RunClock& clock) {
  if (board_) return complete_board(job, out, clock);
  // The first result is revision 1: frames, result.drc, result.glb.
  const int rev = 1;
  const int total = out.patches_total;
  std::vector<StreamFrame> frames = store_result(job.id, rev, out, nullptr);
  store_.delete_patch_frames(job.id, 0);  // the previews are superseded
  remember_state(job.id, out.state);

  JobRecord done = snapshot(job);
  metrics_.observe_stage(done.stage, steady_ms() - clock.stage_started);
  hub_.publish_final(job.id, std::move(frames), total, rev);
  done.state = JobState::kDone;
  done.revision = rev;
  done.progress = 1.0;
  done.patches_total = total;
  done.patches_done = total;
  done.stats = out.stats.is_object() ? out.stats : nlohmann::json::object();
  done.updated_at = now_rfc3339();
  // Stored, then its stream closed (follow sinks become followers), then shown done: a
  // trajectory update, which needs a done job, finds both the record and the followers.
  store_.put_job(done);
  hub_.close(done, final_event(done), true);
  std::lock_guard<std::mutex> lock(mu_);
  job.rec = std::move(done);
}

void JobQueue::end_with_error(Job& job, const Error& e) {
  if (e.code() != ErrorCode::kCanceled) return end_failed(job, error_body(e));
  if (board_) return end_board(job, shutdown_.load() ? JobState::kQueued : JobState::kCanceled, error_body(e));
  if (shutdown_.load()) {
    // Interrupted by the server stopping: the job runs again on the next start.
    JobRecord rec = edit(job, [](JobRecord& r) {
      r.state = JobState::kQueued;
      r.stage.clear();
      r.progress = 0;
      r.patches_done = 0;
    });
    store_.put_job(rec);
    hub_.update(rec);
    hub_.drop_subscribers(job.id);
    return;
  }
  JobRecord rec = edit(job, [&](JobRecord& r) {
    r.state = JobState::kCanceled;
    r.error = error_body(e);
  });
  store_.put_job(rec);
  hub_.close(rec, final_event(rec), false);
}

void JobQueue::end_failed(Job& job, nlohmann::json error) {
  if (board_) return end_board(job, JobState::kFailed, std::move(error));
  JobRecord rec = edit(job, [&](JobRecord& r) {
    r.state = JobState::kFailed;
    r.error = std::move(error);
  });
  store_.put_job(rec);
  hub_.close(rec, final_event(rec), false);
}

std::vector<StreamFrame> JobQueue::store_result(const std::string& id, int revision, const MorphOutput& out,
                                                const nlohmann::json& trajectories) {
  EncodedResult r = encode_result(id, revision, out, trajectories);
  for (const PatchFrameRecord& p : r.records) store_.put_patch_frame(id, revision, p);
  store_.put_revision(r.revision);
  return std::move(r.frames);
}

JobQueue::EncodedResult JobQueue::encode_result(const std::string& id, int revision, const MorphOutput& out,
                                                const nlohmann::json& trajectories) {
  EncodedResult r;
  std::string drc;
  for (const StreamPayload& p : out.payloads) {
    if (p.patches.empty()) throw Error(ErrorCode::kInternal, "engine gave a Draco payload without patches");
    auto f = std::make_shared<const std::string>(encode_frame(p.patches.front(), out.patches_total, revision, p.bytes));
    r.records.push_back({p.patches.front(), store_.put_blob(*f), p.patches});
    drc += *f;
    r.frames.push_back({p.patches, std::move(f)});
  }
  r.revision = {id, revision, store_.put_blob(out.glb), store_.put_blob(drc), trajectories, now_rfc3339()};
  return r;
}

// --- trajectory revisions ---

void JobQueue::remember_state(const std::string& id, std::shared_ptr<MorphState> st) {
  if (!st) return;
  std::lock_guard<std::mutex> lock(mu_);
  states_.erase(std::remove_if(states_.begin(), states_.end(), [&](const auto& p) { return p.first == id; }), states_.end());
  states_.emplace_back(id, std::move(st));
  while (states_.size() > 4) states_.pop_front();
}

std::shared_ptr<MorphState> JobQueue::recall_state(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto& p : states_)
    if (p.first == id) return p.second;
  return nullptr;
}

std::shared_ptr<MorphState> JobQueue::recompute_state(const JobRecord& rec) {
  // Not in memory (restart, evicted): recompute the morph once to get the engine state back.
  auto a = meshes_.get(rec.mesh_a);
  auto b = meshes_.get(rec.mesh_b);
  MorphCallbacks quiet;
  quiet.batch_points = cfg_.stream_batch_points;
  quiet.align = cfg_.align;
  quiet.engine_threads = cfg_.engine_threads;
  attach_uploads(quiet, *a, *b);
  auto state = morph(a->loaded.mesh, b->loaded.mesh, rec.features, quiet).state;
  if (!state) throw Error(ErrorCode::kInternal, "the engine kept no state for trajectory updates");
  remember_state(rec.id, state);
  return state;
}

JobRecord JobQueue::update_trajectories(const std::string& id, const nlohmann::json& body) {
  TrajectoryTurn turn(*this);
  // With the shared queue another node may store the next revision while this one computes
  // it: then it is computed again on the newer record (a few times at most).
  for (int tries = 1;; ++tries) {
    auto rec = get(id);
    if (!rec) throw ServiceError(ServiceCode::kNotFound, "job " + id + " not found", {{"job", id}});
    if (rec->state != JobState::kDone)
      throw ServiceError(ServiceCode::kConflict, "job " + id + " is " + std::string(job_state_name(rec->state)) + "; trajectories need a done job",
                  {{"job", id}, {"state", std::string(job_state_name(rec->state))}});
    nlohmann::json features = rec->features;
    features["trajectories"] = body.at("trajectories");
    if (body.contains("options")) {
      if (!features.contains("options") || !features["options"].is_object()) features["options"] = nlohmann::json::object();
      features["options"].merge_patch(body["options"]);
    }
    auto state = recall_state(id);
    if (!state) state = recompute_state(*rec);
    MorphOutput out = retrajectory(*state, features);
    const int rev = rec->revision + 1;
    rec->features = features;
    rec->revision = rev;
    if (out.stats.is_object()) rec->stats = out.stats;
    rec->updated_at = now_rfc3339();
    // Stored before it is published: a stream subscribing now gets this revision either as its
    // replay or live (StreamHub::attach_finished, publish_revision), never both, never neither.
    std::vector<StreamFrame> frames;
    if (board_) {
      EncodedResult result = encode_result(id, rev, out, body);
      if (!store_revision_board(*rec, result)) {
        if (tries < 3) continue;
        throw ServiceError(ServiceCode::kConflict, "job " + id + " got other trajectory revisions meanwhile; retry", {{"job", id}});
      }
      frames = std::move(result.frames);
    } else {
      frames = store_result(id, rev, out, body);
      store_.put_job(*rec);
    }
    hub_.publish_revision(*rec, rev, out.patches_total, frames);
    return *rec;
  }
}

}  // namespace polymorph::server
