#include "jobs.h"

#include <algorithm>
#include <tuple>

#include "polymorph/core/error.h"
#include "util.h"

namespace polymorph::server {

namespace {

void put_u16(std::string& s, size_t at, uint16_t v) {
  s[at] = static_cast<char>(v & 0xff);
  s[at + 1] = static_cast<char>(v >> 8);
}
void put_u32(std::string& s, size_t at, uint32_t v) {
  for (int i = 0; i < 4; ++i) s[at + static_cast<size_t>(i)] = static_cast<char>((v >> (8 * i)) & 0xff);
}

nlohmann::json error_body(const Error& e) {
  return {{"code", std::string(error_code_name(e.code()))},
          {"message", std::string(e.what())},
          {"details", e.details().is_object() ? e.details() : nlohmann::json::object()}};
}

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

/// The `patch` event announcing a binary frame (stream-event.schema.json#/$defs/Patch).
nlohmann::json patch_event(const std::vector<int>& patches, int total, int revision, size_t bytes, bool replay) {
  return {{"type", "patch"}, {"patch", patches.front()}, {"patches", patches}, {"patches_total", total},
          {"revision", revision}, {"bytes", bytes}, {"replay", replay}};
}

}  // namespace

nlohmann::json job_json(const JobRecord& j) {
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

std::string encode_frame(int patch, int patches_total, int revision, const std::string& payload) {
  std::string f(24, '\0');
  f[0] = 'P';
  f[1] = 'M';
  f[2] = 'P';
  f[3] = 'F';
  put_u16(f, 4, 1);
  put_u16(f, 6, 1);
  put_u32(f, 8, static_cast<uint32_t>(patch));
  put_u32(f, 12, static_cast<uint32_t>(patches_total));
  put_u32(f, 16, static_cast<uint32_t>(revision));
  put_u32(f, 20, static_cast<uint32_t>(payload.size()));
  f += payload;
  return f;
}

JobManager::JobManager(Store& store, MeshCache& meshes, Metrics& metrics, const ServerConfig& cfg)
    : store_(store), meshes_(meshes), metrics_(metrics), cfg_(cfg) {}

JobManager::~JobManager() { stop(); }

void JobManager::start() {
  // A job left running was interrupted (crash, kill -9): it runs again from the start.
  for (JobRecord j : store_.jobs_in_state(JobState::kRunning)) {
    j.state = JobState::kQueued;
    j.stage.clear();
    j.progress = 0;
    j.patches_done = 0;
    j.updated_at = now_rfc3339();
    store_.put_job(j);
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (JobRecord& j : store_.jobs_in_state(JobState::kQueued)) {
      auto live = std::make_shared<Live>();
      live->rec = std::move(j);
      live_[live->rec.id] = live;
      queue_.push_back(live);
    }
    stopping_ = false;
    shutdown_ = false;
  }
  for (int i = 0; i < cfg_.job_workers; ++i) threads_.emplace_back([this] { worker_loop(); });
  cv_.notify_all();
}

void JobManager::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
    shutdown_ = true;
    for (auto& [id, live] : live_) live->cancel = true;
  }
  cv_.notify_all();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
  std::lock_guard<std::mutex> fl(follow_mu_);
  for (auto& [id, list] : followers_)
    for (auto& w : list)
      if (auto s = w.lock()) s->finish();
  followers_.clear();
}

JobRecord JobManager::submit(JobRecord rec) {
  auto live = std::make_shared<Live>();
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (queue_.size() >= cfg_.max_queued_jobs)
      throw Error(ErrorCode::kOverloaded, "the job queue is full (" + std::to_string(queue_.size()) + " jobs waiting)",
                  {{"retry_after_s", 10}});
    long mine = 0;
    for (auto& [id, l] : live_)
      if (l->rec.client == rec.client) ++mine;  // client never changes after creation
    if (mine >= cfg_.max_jobs_per_client)
      throw Error(ErrorCode::kLimitExceeded,
                  "client " + rec.client + " already has " + std::to_string(mine) + " jobs queued or running (limit " +
                      std::to_string(cfg_.max_jobs_per_client) + ")",
                  {{"limit", "jobs_per_client"}, {"max", cfg_.max_jobs_per_client}});
    rec.state = JobState::kQueued;
    rec.created_at = rec.updated_at = now_rfc3339();
    store_.put_job(rec);
    live->rec = rec;
    live_[rec.id] = live;
    queue_.push_back(live);
  }
  cv_.notify_one();
  return rec;
}

std::optional<JobRecord> JobManager::get(const std::string& id) {
  std::shared_ptr<Live> live;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(id);
    if (it != live_.end()) live = it->second;
  }
  if (live) {
    std::lock_guard<std::mutex> lock(live->mu);
    return live->rec;
  }
  return store_.get_job(id);
}

JobRecord JobManager::cancel(const std::string& id) {
  std::unique_lock<std::mutex> lock(mu_);
  auto it = live_.find(id);
  if (it == live_.end()) {
    lock.unlock();
    auto rec = store_.get_job(id);
    if (!rec) throw Error(ErrorCode::kNotFound, "job " + id + " not found", {{"job", id}});
    throw Error(ErrorCode::kConflict, "job " + id + " has already ended (" + std::string(job_state_name(rec->state)) + ")",
                {{"job", id}, {"state", std::string(job_state_name(rec->state))}});
  }
  auto live = it->second;
  std::lock_guard<std::mutex> l2(live->mu);
  if (live->rec.state == JobState::kQueued) {
    queue_.erase(std::remove(queue_.begin(), queue_.end(), live), queue_.end());
    live_.erase(it);
    live->rec.state = JobState::kCanceled;
    live->rec.error = {{"code", "canceled"}, {"message", "job " + id + " was canceled before it started"}, {"details", nlohmann::json::object()}};
    persist(*live);
    finish_sinks(*live, {{"type", "canceled"}, {"job", job_json(live->rec)}});
  } else {
    live->cancel = true;
  }
  return live->rec;
}

bool JobManager::subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow) {
  std::shared_ptr<Live> live;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(id);
    if (it != live_.end()) live = it->second;
  }
  auto send_replay = [&](const JobRecord& rec, const std::vector<Frame>& frames, int revision, int total) {
    sink->send_text(nlohmann::json{{"type", "hello"}, {"job", job_json(rec)}, {"replay", frames.size()}, {"follow", follow}}
                        .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
    for (const Frame& f : frames) {
      sink->send_text(patch_event(f.patches, total, revision, f.bytes->size(), true).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
      sink->send_binary(f.bytes);
    }
  };
  auto final_event = [](const JobRecord& rec) -> nlohmann::json {
    if (rec.state == JobState::kDone) return {{"type", "done"}, {"job", job_json(rec)}};
    if (rec.state == JobState::kCanceled) return {{"type", "canceled"}, {"job", job_json(rec)}};
    nlohmann::json err = rec.error.is_object() ? rec.error
                                               : nlohmann::json{{"code", "internal"}, {"message", "job failed"}, {"details", nlohmann::json::object()}};
    return {{"type", "failed"}, {"job", job_json(rec)}, {"error", err}};
  };
  if (live) {
    std::lock_guard<std::mutex> lock(live->mu);
    if (!is_terminal(live->rec.state)) {
      send_replay(live->rec, live->frames, live->frames_revision, live->patches_total);
      live->sinks.push_back({sink, follow});
      return true;
    }
    // It has just ended (its record and frames are stored): served below like any finished job,
    // so a trajectory update that is already stored is not missed.
  }
  // No revision is stored and published while a finished job's replay is read and sent.
  std::lock_guard<std::mutex> fl(follow_mu_);
  auto rec = store_.get_job(id);
  if (!rec) return false;
  const int revision = rec->revision;
  std::vector<Frame> frames;
  int total = rec->patches_total;
  for (PatchFrameRecord& p : store_.patch_frames(id, revision)) {
    auto bytes = store_.get_blob(p.sha256);
    if (!bytes || p.patch < 0 || p.patches.empty()) continue;
    total = std::max(total, p.patches.back() + 1);
    frames.push_back({std::move(p.patches), std::make_shared<const std::string>(std::move(*bytes))});
  }
  send_replay(*rec, frames, revision, std::max(total, 1));
  sink->send_text(final_event(*rec).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  if (follow && rec->state == JobState::kDone)
    add_follower(id, sink);  // stays open for the revisions of trajectory updates
  else
    sink->finish();
  return true;
}

void JobManager::add_follower(const std::string& id, const std::shared_ptr<StreamSink>& sink) {
  // Drop the followers that have gone (closed by the client, idle, 1008) of every job.
  for (auto it = followers_.begin(); it != followers_.end();) {
    auto& list = it->second;
    list.erase(std::remove_if(list.begin(), list.end(), [](const std::weak_ptr<StreamSink>& w) { return w.expired(); }), list.end());
    it = list.empty() ? followers_.erase(it) : std::next(it);
  }
  followers_[id].push_back(sink);
}

void JobManager::publish_revision(const std::string& id, int revision, int patches_total, const std::vector<Frame>& frames,
                                  const JobRecord& rec) {
  auto it = followers_.find(id);
  if (it == followers_.end()) return;
  std::vector<std::shared_ptr<StreamSink>> sinks;
  for (auto& w : it->second)
    if (auto s = w.lock()) sinks.push_back(std::move(s));
  if (sinks.empty()) {
    followers_.erase(it);
    return;
  }
  std::vector<std::string> events;
  for (const Frame& f : frames)
    events.push_back(patch_event(f.patches, patches_total, revision, f.bytes->size(), false)
                         .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  const std::string done = nlohmann::json{{"type", "revision"}, {"revision", revision}, {"frames", frames.size()}, {"job", job_json(rec)}}
                               .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  for (const auto& s : sinks) {
    for (size_t i = 0; i < frames.size(); ++i) {
      s->send_text(events[i]);
      s->send_binary(frames[i].bytes);
    }
    s->send_text(done);
  }
}

void JobManager::worker_loop() {
  for (;;) {
    std::shared_ptr<Live> live;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      live = queue_.front();
      queue_.pop_front();
    }
    run_job(live);
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(live->rec.id);
    if (it != live_.end() && it->second == live && live->rec.state != JobState::kQueued) live_.erase(it);
  }
}

void JobManager::persist(Live& live) {
  live.rec.updated_at = now_rfc3339();
  store_.put_job(live.rec);
}

void JobManager::publish_text(Live& live, const nlohmann::json& event) {
  std::string text = event.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  live.sinks.erase(std::remove_if(live.sinks.begin(), live.sinks.end(),
                                  [&](const Subscriber& sub) {
                                    auto s = sub.sink.lock();
                                    if (!s) return true;
                                    s->send_text(text);
                                    return false;
                                  }),
                   live.sinks.end());
}

void JobManager::publish_frame(Live& live, const Frame& frame, bool replay) {
  publish_text(live, patch_event(frame.patches, live.patches_total, live.frames_revision, frame.bytes->size(), replay));
  for (auto& sub : live.sinks)
    if (auto s = sub.sink.lock()) s->send_binary(frame.bytes);
}

std::vector<JobManager::Frame> JobManager::store_result(const std::string& id, int revision, const MorphOutput& out,
                                                        const nlohmann::json& trajectories) {
  std::vector<Frame> frames;
  std::string drc;
  for (const StreamPayload& p : out.payloads) {
    if (p.patches.empty()) throw Error(ErrorCode::kInternal, "engine gave a Draco payload without patches");
    auto f = std::make_shared<const std::string>(encode_frame(p.patches.front(), out.patches_total, revision, p.bytes));
    store_.put_patch_frame(id, revision, {p.patches.front(), store_.put_blob(*f), p.patches});
    drc += *f;
    frames.push_back({p.patches, std::move(f)});
  }
  store_.put_revision({id, revision, store_.put_blob(out.glb), store_.put_blob(drc), trajectories, now_rfc3339()});
  return frames;
}

void JobManager::finish_sinks(Live& live, const nlohmann::json& final_event, bool keep_followers) {
  publish_text(live, final_event);
  std::unique_lock<std::mutex> fl(follow_mu_, std::defer_lock);
  if (keep_followers) fl.lock();
  for (auto& sub : live.sinks)
    if (auto s = sub.sink.lock()) {
      if (keep_followers && sub.follow)
        add_follower(live.rec.id, s);
      else
        s->finish();
    }
  live.sinks.clear();
}

void JobManager::run_job(const std::shared_ptr<Live>& live) {
  const std::string id = live->rec.id;
  double stage_started = steady_ms();
  {
    std::lock_guard<std::mutex> lock(live->mu);
    live->rec.state = JobState::kRunning;
    live->rec.attempts += 1;
    live->rec.stage = "load";
    live->rec.progress = 0;
    live->rec.patches_done = 0;
    live->rec.patches_total = -1;
    live->rec.error = nullptr;
    live->frames.clear();
    live->frames_revision = 0;
    live->patches_total = 0;
    persist(*live);
    publish_text(*live, {{"type", "progress"}, {"stage", "load"}, {"progress", 0.0}, {"job_progress", 0.0}});
  }
  try {
    store_.delete_patch_frames(id, 0);
    auto a = meshes_.get(live->rec.mesh_a);
    auto b = meshes_.get(live->rec.mesh_b);
    MorphCallbacks cb;
    cb.cancel = &live->cancel;
    cb.batch_points = cfg_.stream_batch_points;
    cb.align = cfg_.align;
    // A glTF upload's embedded base color texture travels with the job (kept or cross-faded).
    for (auto [entry, bytes, format] : {std::tuple{a.get(), &cb.upload_a, &cb.format_a}, std::tuple{b.get(), &cb.upload_b, &cb.format_b}}) {
      if (entry->record.format != "glb" && entry->record.format != "gltf") continue;
      *bytes = store_.get_blob(entry->record.sha256).value_or("");
      *format = entry->record.format;
    }
    cb.on_progress = [&](const std::string& stage, double f) {
      std::lock_guard<std::mutex> lock(live->mu);
      const double now = steady_ms();
      const bool new_stage = stage != live->rec.stage;
      if (new_stage) {
        metrics_.observe_stage(live->rec.stage, now - stage_started);
        stage_started = now;
        live->rec.stage = stage;
      }
      double jf = job_fraction(stage, f);
      if (jf >= 0) live->rec.progress = std::max(live->rec.progress, jf);
      if (new_stage) persist(*live);
      if (new_stage || f >= 1.0 || now - live->last_event_ms >= 50) {
        live->last_event_ms = now;
        publish_text(*live, {{"type", "progress"}, {"stage", stage}, {"progress", std::clamp(f, 0.0, 1.0)},
                             {"job_progress", live->rec.progress}});
      }
    };
    cb.on_patch_done = [&](int done, int total) {
      std::lock_guard<std::mutex> lock(live->mu);
      live->rec.patches_total = total;
      live->rec.patches_done = done;
      persist(*live);
    };
    // A batch of finished patches (a preview: straight trajectories): stored for late
    // subscribers and for a restart while the job runs, then sent.
    cb.on_frame = [&](const std::vector<int>& patches, int total, std::string payload) {
      if (patches.empty() || total <= 0 || patches.front() < 0 || patches.back() >= total)
        throw Error(ErrorCode::kInternal, "engine reported a frame of " + std::to_string(patches.size()) + " patches of " + std::to_string(total));
      Frame f{patches, std::make_shared<const std::string>(encode_frame(patches.front(), total, 0, payload))};
      store_.put_patch_frame(id, 0, {patches.front(), store_.put_blob(*f.bytes), patches});
      std::lock_guard<std::mutex> lock(live->mu);
      live->patches_total = total;
      live->frames.push_back(f);
      publish_frame(*live, f, false);
    };

    MorphOutput out = morph(a->loaded.mesh, b->loaded.mesh, live->rec.features, cb);

    // The first result is revision 1: frames, result.drc, result.glb.
    const int rev = 1;
    const int total = out.patches_total;
    std::vector<Frame> frames = store_result(id, rev, out, nullptr);
    store_.delete_patch_frames(id, 0);  // the previews are superseded
    remember_state(id, out.state);

    std::lock_guard<std::mutex> lock(live->mu);
    metrics_.observe_stage(live->rec.stage, steady_ms() - stage_started);
    // Clients get every final frame that differs from the preview of the same batch, and the
    // batches that were still pending when the overlay ended (sent once, final).
    std::vector<const Frame*> to_send;
    for (const Frame& f : frames) {
      const bool same = std::any_of(live->frames.begin(), live->frames.end(), [&](const Frame& old) {
        return old.patches == f.patches && old.bytes->size() == f.bytes->size() &&
               old.bytes->compare(24, std::string::npos, *f.bytes, 24, std::string::npos) == 0;
      });
      if (!same) to_send.push_back(&f);
    }
    live->frames = frames;
    live->frames_revision = rev;
    live->patches_total = total;
    for (const Frame* f : to_send) publish_frame(*live, *f, false);
    live->rec.state = JobState::kDone;
    live->rec.revision = rev;
    live->rec.progress = 1.0;
    live->rec.patches_total = total;
    live->rec.patches_done = total;
    live->rec.stats = out.stats.is_object() ? out.stats : nlohmann::json::object();
    persist(*live);
    finish_sinks(*live, {{"type", "done"}, {"job", job_json(live->rec)}}, true);
  } catch (const Error& e) {
    std::lock_guard<std::mutex> lock(live->mu);
    const bool shutting_down = e.code() == ErrorCode::kCanceled && shutdown_.load();
    if (shutting_down) {
      // Interrupted by the server stopping: the job runs again on the next start.
      live->rec.state = JobState::kQueued;
      live->rec.stage.clear();
      live->rec.progress = 0;
      live->rec.patches_done = 0;
      persist(*live);
      for (auto& sub : live->sinks)
        if (auto s = sub.sink.lock()) s->finish();
      live->sinks.clear();
    } else if (e.code() == ErrorCode::kCanceled) {
      live->rec.state = JobState::kCanceled;
      live->rec.error = error_body(e);
      persist(*live);
      finish_sinks(*live, {{"type", "canceled"}, {"job", job_json(live->rec)}});
    } else {
      live->rec.state = JobState::kFailed;
      live->rec.error = error_body(e);
      persist(*live);
      finish_sinks(*live, {{"type", "failed"}, {"job", job_json(live->rec)}, {"error", live->rec.error}});
    }
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(live->mu);
    live->rec.state = JobState::kFailed;
    live->rec.error = {{"code", "internal"}, {"message", std::string("internal error: ") + e.what()}, {"details", nlohmann::json::object()}};
    persist(*live);
    finish_sinks(*live, {{"type", "failed"}, {"job", job_json(live->rec)}, {"error", live->rec.error}});
  }
}

void JobManager::remember_state(const std::string& id, std::shared_ptr<MorphState> st) {
  if (!st) return;
  std::lock_guard<std::mutex> lock(states_mu_);
  states_.erase(std::remove_if(states_.begin(), states_.end(), [&](const auto& p) { return p.first == id; }), states_.end());
  states_.emplace_back(id, std::move(st));
  while (states_.size() > 4) states_.pop_front();
}

std::shared_ptr<MorphState> JobManager::recall_state(const std::string& id) {
  std::lock_guard<std::mutex> lock(states_mu_);
  for (auto& p : states_)
    if (p.first == id) return p.second;
  return nullptr;
}

JobRecord JobManager::update_trajectories(const std::string& id, const nlohmann::json& body) {
  std::lock_guard<std::mutex> tl(traj_mu_);
  auto rec = get(id);
  if (!rec) throw Error(ErrorCode::kNotFound, "job " + id + " not found", {{"job", id}});
  if (rec->state != JobState::kDone)
    throw Error(ErrorCode::kConflict, "job " + id + " is " + std::string(job_state_name(rec->state)) + "; trajectories need a done job",
                {{"job", id}, {"state", std::string(job_state_name(rec->state))}});
  nlohmann::json features = rec->features;
  features["trajectories"] = body.at("trajectories");
  if (body.contains("options")) {
    if (!features.contains("options") || !features["options"].is_object()) features["options"] = nlohmann::json::object();
    features["options"].merge_patch(body["options"]);
  }
  auto state = recall_state(id);
  if (!state) {
    // Not in memory (restart, evicted): recompute the morph once to get the engine state back.
    auto a = meshes_.get(rec->mesh_a);
    auto b = meshes_.get(rec->mesh_b);
    MorphCallbacks quiet;
    quiet.batch_points = cfg_.stream_batch_points;
    quiet.align = cfg_.align;
    state = morph(a->loaded.mesh, b->loaded.mesh, rec->features, quiet).state;
    if (!state) throw Error(ErrorCode::kInternal, "the engine kept no state for trajectory updates");
    remember_state(id, state);
  }
  MorphOutput out = retrajectory(*state, features);
  const int rev = rec->revision + 1;
  rec->features = features;
  rec->revision = rev;
  if (out.stats.is_object()) rec->stats = out.stats;
  rec->updated_at = now_rfc3339();
  // Stored and sent under follow_mu_: a stream subscribing now gets this revision either as its
  // replay or live, never both, never neither.
  std::lock_guard<std::mutex> fl(follow_mu_);
  std::vector<Frame> frames = store_result(id, rev, out, body);
  store_.put_job(*rec);
  publish_revision(id, rev, out.patches_total, frames, *rec);
  return *rec;
}

size_t JobManager::waiting() const {
  std::lock_guard<std::mutex> lock(mu_);
  return queue_.size();
}

std::map<std::string, long> JobManager::counts_by_state() {
  std::map<std::string, long> out = {{"queued", 0}, {"running", 0}, {"done", 0}, {"failed", 0}, {"canceled", 0}};
  for (const JobRecord& j : store_.list_jobs()) ++out[std::string(job_state_name(j.state))];
  return out;
}

}  // namespace polymorph::server
