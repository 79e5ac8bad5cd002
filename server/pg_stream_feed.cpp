#include "pg_stream_feed.h"

#include <iostream>

#include "job_json.h"
#include "job_queue.h"
#include "pg_store.h"
#include "service_error.h"
#include "stream_hub.h"
#include "util.h"

namespace polymorph::server {

namespace {

constexpr int kPollMs = 500;

/// patches_total from a frame's envelope (proto/stream-frames.md).
int envelope_total(const std::string& bytes) {
  if (bytes.size() < kStreamFrameHeaderBytes) return 0;
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(static_cast<unsigned char>(bytes[12 + static_cast<size_t>(i)])) << (8 * i);
  return static_cast<int>(v);
}

nlohmann::json failed_event(const std::string& code, const std::string& message) {
  return {{"type", "failed"}, {"error", {{"code", code}, {"message", message}, {"details", nlohmann::json::object()}}}};
}

}  // namespace

PgStreamFeed::PgStreamFeed(PgStore& store, StreamHub& hub) : store_(store), hub_(hub) {}

PgStreamFeed::~PgStreamFeed() { stop(); }

void PgStreamFeed::start() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = false;
  }
  thread_ = std::thread([this] { loop(); });
}

void PgStreamFeed::stop() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

bool PgStreamFeed::subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    pending_.push_back({id, sink, follow});
  }
  cv_.notify_all();
  return true;
}

void PgStreamFeed::poke(const std::string& id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    dirty_.insert(id);
  }
  cv_.notify_all();
}

void PgStreamFeed::poke_all() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    all_dirty_ = true;
  }
  cv_.notify_all();
}

void PgStreamFeed::progress(const std::string& id, int attempt, nlohmann::json event) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (progress_.size() > 10000) return;  // the feed is stuck (database down): progress can wait
    progress_.emplace_back(id, attempt, std::move(event));
  }
  cv_.notify_all();
}

void PgStreamFeed::loop() {
  double next_poll = steady_ms() + kPollMs;
  for (;;) {
    std::deque<Pending> pending;
    std::set<std::string> dirty;
    std::deque<std::tuple<std::string, int, nlohmann::json>> progress;
    bool all = false;
    {
      std::unique_lock<std::mutex> lock(mu_);
      const auto wait = std::chrono::milliseconds(std::max(1, static_cast<int>(next_poll - steady_ms())));
      cv_.wait_for(lock, wait, [&] { return stop_ || !pending_.empty() || !dirty_.empty() || all_dirty_ || !progress_.empty(); });
      if (stop_) return;
      pending.swap(pending_);
      dirty.swap(dirty_);
      progress.swap(progress_);
      all = all_dirty_;
      all_dirty_ = false;
    }
    if (steady_ms() >= next_poll) {
      all = true;
      next_poll = steady_ms() + kPollMs;
    }
    for (const Pending& p : pending) attach(p);
    if (all) {
      dirty.clear();
      for (const auto& [id, f] : followed_) dirty.insert(id);
    }
    for (const std::string& id : dirty) refresh(id);
    for (auto& [id, attempt, event] : progress) {
      auto it = followed_.find(id);
      if (it == followed_.end() || !it->second.live) continue;
      if (attempt > it->second.attempt) refresh(id);  // a new attempt started: restart its stream first
      it = followed_.find(id);
      if (it == followed_.end() || !it->second.live || attempt != it->second.attempt) continue;
      JobRecord& rec = it->second.rec;
      rec.stage = event.value("stage", rec.stage);
      rec.progress = std::max(rec.progress, event.value("job_progress", rec.progress));
      hub_.update(rec, event);
    }
  }
}

// --- subscribing ---

void PgStreamFeed::attach(const Pending& p) {
  try {
    auto it = followed_.find(p.id);
    if (it != followed_.end() && it->second.live && hub_.attach_live(p.id, p.sink, p.follow)) return;
    auto rec = store_.get_job(p.id);
    if (!rec) {
      p.sink->send_text(event_text(failed_event("not_found", "job " + p.id + " not found")));
      p.sink->finish();
      return;
    }
    if (is_terminal(rec->state)) return attach_finished(p, *rec);
    // Its live stream on this node: the record, then the previews of the current attempt so far
    // (kept by the hub for this subscriber's replay and later ones), then the subscriber.
    Followed f;
    f.live = true;
    f.attempt = rec->attempts;
    f.rec = *rec;
    hub_.open(*rec);
    std::vector<PatchFrameRecord> previews;
    store_.with([&](pg::Connection& c) {
      pg::Result r = c.exec("SELECT seq, attempt, revision, patch, sha256, patches FROM frames WHERE job_id = $1 ORDER BY seq",
                            pg::Params().add(p.id));
      for (int i = 0; i < r.rows(); ++i) {
        f.last_seq = r.i64(i, 0);
        if (r.i32(i, 2) == 0 && r.i32(i, 1) == f.attempt) previews.push_back(PgStore::frame_row(r, i, 3));
      }
    });
    for (PatchFrameRecord& pf : previews)
      if (auto bytes = store_.get_blob(pf.sha256)) {
        const int total = envelope_total(*bytes);
        hub_.publish_preview(p.id, {std::move(pf.patches), std::make_shared<const std::string>(std::move(*bytes))}, total);
      }
    followed_[p.id] = std::move(f);
    hub_.attach_live(p.id, p.sink, p.follow);
  } catch (const ServiceError& e) {
    p.sink->send_text(event_text(failed_event(std::string(service_code_name(e.code())), e.what())));
    p.sink->finish();
  } catch (const std::exception& e) {
    p.sink->send_text(event_text(failed_event("internal", std::string("internal error: ") + e.what())));
    p.sink->finish();
  }
}

void PgStreamFeed::attach_finished(const Pending& p, const JobRecord& rec) {
  for (;;) {
    auto replay = read_replay(store_, p.id);
    if (!replay) {
      p.sink->send_text(event_text(failed_event("not_found", "job " + p.id + " not found")));
      p.sink->finish();
      return;
    }
    if (!hub_.attach_finished(*replay, p.sink, p.follow)) continue;  // a newer revision came meanwhile
    if (p.follow && replay->job.state == JobState::kDone) {
      Followed& f = followed_[p.id];
      if (!f.live) {
        f.revision = std::max(f.revision, replay->revision);
        f.rec = rec;
      }
    }
    return;
  }
}

// --- following ---

void PgStreamFeed::refresh(const std::string& id) {
  auto it = followed_.find(id);
  if (it == followed_.end()) return;
  try {
    auto rec = store_.get_job(id);
    if (!rec) {
      followed_.erase(it);
      return;
    }
    Followed& f = it->second;
    if (f.live) refresh_live(id, f, *rec);
    if (!f.live && (f.rec.state == JobState::kDone)) refresh_done(id, f, *rec);
    if (!f.live && (f.rec.state != JobState::kDone || !hub_.has_sinks(id))) followed_.erase(id);
  } catch (const std::exception& e) {
    // The database is down or the job's blobs cannot be read: the next poll tries again.
    (void)e;
  }
}

void PgStreamFeed::refresh_live(const std::string& id, Followed& f, const JobRecord& rec) {
  // A new attempt: the stream starts again (as a restart on one node does).
  if (rec.attempts != f.attempt) {
    hub_.restart(rec, {{"type", "progress"}, {"stage", "load"}, {"progress", 0.0}, {"job_progress", 0.0}});
    f.attempt = rec.attempts;
  }
  struct Row {
    int64_t seq;
    bool preview;  ///< a preview of the attempt the stream shows (else: stale, or a final frame read below)
    PatchFrameRecord frame;
  };
  std::vector<Row> fresh;
  store_.with([&](pg::Connection& c) {
    pg::Result r = c.exec("SELECT seq, attempt, revision, patch, sha256, patches FROM frames WHERE job_id = $1 AND seq > $2 ORDER BY seq",
                          pg::Params().add(id).add(static_cast<long>(f.last_seq)));
    for (int i = 0; i < r.rows(); ++i)
      fresh.push_back({r.i64(i, 0), r.i32(i, 2) == 0 && r.i32(i, 1) == f.attempt, PgStore::frame_row(r, i, 3)});
  });
  for (Row& row : fresh) {
    if (row.preview) {
      auto bytes = store_.get_blob(row.frame.sha256);
      if (!bytes) break;  // try again at the next poll, from this frame on
      const int total = envelope_total(*bytes);
      hub_.publish_preview(id, {std::move(row.frame.patches), std::make_shared<const std::string>(std::move(*bytes))}, total);
    }
    f.last_seq = row.seq;
  }
  if (rec.state == JobState::kDone) {
    // The first revision's frames replace the previews; its followers stay for later revisions.
    auto first = read_replay(store_, id, 1);
    if (!first) return;
    JobRecord at_first = rec;
    at_first.revision = 1;
    hub_.publish_final(id, std::move(first->frames), first->patches_total, 1);
    hub_.close(at_first, final_event(at_first), true);
    f.live = false;
    f.revision = 1;
    f.rec = rec;
  } else if (is_terminal(rec.state)) {
    hub_.close(rec, final_event(rec), false);
    f.live = false;
    f.rec = rec;
  } else if (rec.updated_at != f.rec.updated_at || rec.state != f.rec.state) {
    f.rec = rec;
    hub_.update(rec);
  }
}

void PgStreamFeed::refresh_done(const std::string& id, Followed& f, const JobRecord& rec) {
  // Trajectory revisions stored by any node, in order; followers that have one already (the
  // node that stored it sent it at once) are skipped by the hub.
  while (f.revision < rec.revision) {
    auto next = read_replay(store_, id, f.revision + 1);
    if (!next) return;
    hub_.publish_revision(rec, f.revision + 1, next->patches_total, next->frames);
    ++f.revision;
  }
  f.rec = rec;
}

}  // namespace polymorph::server
