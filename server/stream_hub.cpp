#include "stream_hub.h"

#include <algorithm>

#include "job_json.h"

namespace polymorph::server {

// --- the job's live stream ---

void StreamHub::open(const JobRecord& job) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    live_[job.id].job = job;
  }
}

void StreamHub::restart(const JobRecord& job, const nlohmann::json& event) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    LiveStream& s = live_[job.id];
    s.job = job;
    s.frames.clear();
    s.frames_revision = 0;
    s.patches_total = 0;
    broadcast(s, event);
  }
  deliver();
}

void StreamHub::update(const JobRecord& job, const nlohmann::json& event) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(job.id);
    if (it == live_.end()) return;
    it->second.job = job;
    if (!event.is_null()) broadcast(it->second, event);
  }
  deliver();
}

void StreamHub::publish_preview(const std::string& job_id, StreamFrame frame, int patches_total) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(job_id);
    if (it == live_.end()) return;
    LiveStream& s = it->second;
    s.patches_total = patches_total;
    s.frames.push_back(std::move(frame));
    broadcast_frame(s, s.frames.back());
  }
  deliver();
}

void StreamHub::publish_final(const std::string& job_id, std::vector<StreamFrame> frames, int patches_total, int revision) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(job_id);
    if (it == live_.end()) return;
    LiveStream& s = it->second;
    // Clients get every final frame that differs from the preview of the same batch, and the
    // batches that were still pending when the overlay ended (sent once, final).
    std::vector<size_t> to_send;
    for (size_t i = 0; i < frames.size(); ++i) {
      const bool same = std::any_of(s.frames.begin(), s.frames.end(), [&](const StreamFrame& old) { return same_payload(old, frames[i]); });
      if (!same) to_send.push_back(i);
    }
    s.frames = std::move(frames);
    s.frames_revision = revision;
    s.patches_total = patches_total;
    for (size_t i : to_send) broadcast_frame(s, s.frames[i]);
  }
  deliver();
}

void StreamHub::close(const JobRecord& job, const nlohmann::json& final_event, bool keep_followers) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(job.id);
    if (it == live_.end()) return;
    LiveStream& s = it->second;
    broadcast(s, final_event);
    for (const Subscriber& sub : s.subscribers)
      if (auto sink = sub.sink.lock()) {
        if (keep_followers && sub.follow)
          add_follower(job.id, sink, job.revision);
        else
          queue_finish(sink);
      }
    live_.erase(it);
  }
  deliver();
}

void StreamHub::drop_subscribers(const std::string& job_id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(job_id);
    if (it == live_.end()) return;
    for (const auto& sink : sinks_of(it->second)) queue_finish(sink);
    it->second.subscribers.clear();
  }
  deliver();
}

bool StreamHub::attach_live(const std::string& job_id, const std::shared_ptr<StreamSink>& sink, bool follow) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = live_.find(job_id);
    if (it == live_.end()) return false;
    LiveStream& s = it->second;
    queue_hello(sink, s.job, follow, s.frames, s.patches_total, s.frames_revision);
    s.subscribers.push_back({sink, follow});
  }
  deliver();
  return true;
}

// --- finished jobs and their follow streams ---

bool StreamHub::attach_finished(const FinishedReplay& replay, const std::shared_ptr<StreamSink>& sink, bool follow) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    // A revision stored after `replay` was read and already published: the replay would miss it.
    auto it = followers_.find(replay.job.id);
    if (it != followers_.end() && it->second.published > replay.revision) return false;
    queue_hello(sink, replay.job, follow, replay.frames, replay.patches_total, replay.revision);
    queue_text(sink, event_text(final_event(replay.job)));
    if (follow && replay.job.state == JobState::kDone)
      add_follower(replay.job.id, sink, replay.revision);  // stays open for the revisions of trajectory updates
    else
      queue_finish(sink);
  }
  deliver();
  return true;
}

void StreamHub::publish_revision(const JobRecord& job, int revision, int patches_total, const std::vector<StreamFrame>& frames) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    Followers& f = followers_[job.id];
    f.published = std::max(f.published, revision);
    std::vector<std::shared_ptr<StreamSink>> sinks;
    for (Follower& w : f.sinks)
      if (auto s = w.sink.lock(); s && w.revision < revision) {
        w.revision = revision;  // a follower that got it as its replay gets it once
        sinks.push_back(std::move(s));
      }
    const std::string done = event_text({{"type", "revision"}, {"revision", revision}, {"frames", frames.size()}, {"job", job_json(job)}});
    for (const auto& s : sinks) {
      for (const StreamFrame& fr : frames) queue_frame(s, patch_event(fr, patches_total, revision, false), fr);
      queue_text(s, done);
    }
  }
  deliver();
}

void StreamHub::close_followers() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto& [id, f] : followers_)
      for (const Follower& w : f.sinks)
        if (auto s = w.sink.lock()) queue_finish(s);
    followers_.clear();
  }
  deliver();
}

bool StreamHub::has_sinks(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  if (auto it = live_.find(job_id); it != live_.end())
    for (const Subscriber& sub : it->second.subscribers)
      if (!sub.sink.expired()) return true;
  if (auto it = followers_.find(job_id); it != followers_.end())
    for (const Follower& w : it->second.sinks)
      if (!w.sink.expired()) return true;
  return false;
}

void StreamHub::add_follower(const std::string& job_id, const std::shared_ptr<StreamSink>& sink, int revision) {
  // Drop the followers that have gone (closed by the client, idle, 1008) of every job; a job's
  // entry stays while it has published a revision (attach_finished compares with it).
  for (auto it = followers_.begin(); it != followers_.end();) {
    auto& list = it->second.sinks;
    list.erase(std::remove_if(list.begin(), list.end(), [](const Follower& w) { return w.sink.expired(); }), list.end());
    it = list.empty() && it->second.published == 0 ? followers_.erase(it) : std::next(it);
  }
  followers_[job_id].sinks.push_back({sink, revision});
}

// --- messages (queued under mu_, delivered after it) ---

void StreamHub::queue(Outgoing message) {
  outbox_.push_back(std::move(message));
  ++queued_;
}

void StreamHub::queue_text(const std::shared_ptr<StreamSink>& sink, std::string text) { queue({sink, std::move(text), nullptr, false}); }

void StreamHub::queue_frame(const std::shared_ptr<StreamSink>& sink, const nlohmann::json& event, const StreamFrame& frame) {
  queue_text(sink, event_text(event));
  queue({sink, {}, frame.bytes, false});
}

void StreamHub::queue_finish(const std::shared_ptr<StreamSink>& sink) { queue({sink, {}, nullptr, true}); }

void StreamHub::queue_hello(const std::shared_ptr<StreamSink>& sink, const JobRecord& job, bool follow,
                            const std::vector<StreamFrame>& frames, int patches_total, int revision) {
  queue_text(sink, event_text({{"type", "hello"}, {"job", job_json(job)}, {"replay", frames.size()}, {"follow", follow}}));
  for (const StreamFrame& f : frames) queue_frame(sink, patch_event(f, patches_total, revision, true), f);
}

std::vector<std::shared_ptr<StreamSink>> StreamHub::sinks_of(LiveStream& s) {
  std::vector<std::shared_ptr<StreamSink>> out;
  s.subscribers.erase(std::remove_if(s.subscribers.begin(), s.subscribers.end(),
                                     [&](const Subscriber& sub) {
                                       auto sink = sub.sink.lock();
                                       if (!sink) return true;
                                       out.push_back(std::move(sink));
                                       return false;
                                     }),
                      s.subscribers.end());
  return out;
}

void StreamHub::broadcast(LiveStream& s, const nlohmann::json& event) {
  const std::string text = event_text(event);
  for (const auto& sink : sinks_of(s)) queue_text(sink, text);
}

void StreamHub::broadcast_frame(LiveStream& s, const StreamFrame& frame) {
  const std::string text = event_text(patch_event(frame, s.patches_total, s.frames_revision, false));
  for (const auto& sink : sinks_of(s)) {
    queue_text(sink, text);
    queue({sink, {}, frame.bytes, false});
  }
}

void StreamHub::deliver() {
  std::unique_lock<std::mutex> lock(mu_);
  // Returns once everything queued so far (this caller's messages too) is with the sinks, as
  // when the sinks were called under the lock: a trajectory update's frames are queued on
  // the sockets before its PUT answers.
  const uint64_t mine = queued_;
  while (delivered_ < mine) {
    if (delivering_) {
      delivered_cv_.wait(lock);
      continue;
    }
    delivering_ = true;
    std::deque<Outgoing> batch;
    batch.swap(outbox_);
    const uint64_t upto = queued_;
    lock.unlock();
    try {
      for (Outgoing& o : batch) {
        if (o.finish)
          o.sink->finish();
        else if (o.bytes)
          o.sink->send_binary(std::move(o.bytes));
        else
          o.sink->send_text(std::move(o.text));
      }
    } catch (...) {
      lock.lock();
      delivered_ = upto;
      delivering_ = false;
      delivered_cv_.notify_all();
      throw;
    }
    lock.lock();
    delivered_ = upto;
    delivering_ = false;
    delivered_cv_.notify_all();
  }
}

}  // namespace polymorph::server
