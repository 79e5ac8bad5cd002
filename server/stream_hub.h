#pragma once
// The streams of jobs: the subscribers of a queued or running job, the replay a late subscriber
// gets (the frames sent so far), closing at the end of the job, and the follow streams of done
// jobs that get the revisions of trajectory updates (proto/stream-frames.md).
//
// One mutex guards the hub's state and nothing else happens under it: what a sink must get is
// queued under the lock and handed to the sinks after it, in order, by one thread at a time
// (deliver()). The hub never reads or writes the Store: callers give it what it sends.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "store.h"
#include "stream_frames.h"

namespace polymorph::server {

/// Where stream messages go (a WebSocket session). Calls come from any thread, in order;
/// implementations queue them and must not block (nor call the hub).
class StreamSink {
 public:
  virtual ~StreamSink() = default;
  virtual void send_text(std::string json) = 0;
  virtual void send_binary(std::shared_ptr<const std::string> bytes) = 0;
  /// No more messages: close the stream after the queued ones are written.
  virtual void finish() = 0;
};

/// What a subscriber of a finished job gets, as read from the Store.
struct FinishedReplay {
  JobRecord job;
  int revision = 0;                 ///< the newest revision (its frames are `frames`)
  int patches_total = 1;
  std::vector<StreamFrame> frames;
};

class StreamHub {
 public:
  /// A job's stream opens when the job is queued: subscribers get `hello` (with `job`), then
  /// the live events.
  void open(const JobRecord& job);
  /// A new run of the job: the frames of an earlier attempt are dropped; `event` goes to the
  /// subscribers.
  void restart(const JobRecord& job, const nlohmann::json& event);
  /// The job's record for the `hello` of later subscribers and, unless null, an event for the
  /// current ones.
  void update(const JobRecord& job, const nlohmann::json& event = nullptr);
  /// A preview frame (revision 0): kept for late subscribers and sent.
  void publish_preview(const std::string& job_id, StreamFrame frame, int patches_total);
  /// The final frames of `revision` replace the replay; the subscribers get every one that
  /// differs from the preview of the same batch and the batches that had no preview.
  void publish_final(const std::string& job_id, std::vector<StreamFrame> frames, int patches_total, int revision);
  /// Sends `final_event` and closes the job's stream; with keep_followers (a done job) the
  /// follow sinks stay open and become followers at the job's revision.
  void close(const JobRecord& job, const nlohmann::json& final_event, bool keep_followers);
  /// Closes the subscribers without a final event (the server stops; the job runs again on the
  /// next start). The stream stays open for later subscribers.
  void drop_subscribers(const std::string& job_id);

  /// Sends hello + the frames so far and adds the sink to the job's live stream; false when the
  /// job has no open stream (unknown or finished: see attach_finished).
  bool attach_live(const std::string& job_id, const std::shared_ptr<StreamSink>& sink, bool follow);
  /// Sends a finished job's replay and its final event; a follow sink of a done job stays open
  /// for the later revisions. false (nothing sent) when a newer revision than `replay.revision`
  /// has been published meanwhile: read the Store again.
  bool attach_finished(const FinishedReplay& replay, const std::shared_ptr<StreamSink>& sink, bool follow);
  /// A trajectory update's revision (already stored) to the job's followers: its `patch`
  /// events and frames, then a `revision` event. Followers that have it already are skipped.
  void publish_revision(const JobRecord& job, int revision, int patches_total, const std::vector<StreamFrame>& frames);
  /// Closes every follow stream (server stopping).
  void close_followers();
  /// The job has subscribers or followers on this node (the PostgreSQL feed stops following a
  /// done job that has none).
  bool has_sinks(const std::string& job_id);

 private:
  struct Subscriber {
    std::weak_ptr<StreamSink> sink;
    bool follow = false;  ///< stays open after `done` (becomes a follower)
  };
  /// The stream of a queued or running job.
  struct LiveStream {
    JobRecord job;
    int frames_revision = 0;
    int patches_total = 0;
    std::vector<StreamFrame> frames;  ///< sent so far, in patch order (what a late subscriber gets)
    std::vector<Subscriber> subscribers;
  };
  struct Follower {
    std::weak_ptr<StreamSink> sink;
    int revision = 0;  ///< the newest revision it has
  };
  /// Follow streams of a done job.
  struct Followers {
    int published = 0;  ///< newest revision published to followers (0: none since start)
    std::vector<Follower> sinks;
  };
  /// One message for one sink, handed over by deliver().
  struct Outgoing {
    std::shared_ptr<StreamSink> sink;
    std::string text;
    std::shared_ptr<const std::string> bytes;  ///< a binary frame, else text (or finish)
    bool finish = false;
  };

  // Under mu_: what the sinks get is queued in outbox_.
  void queue(Outgoing message);
  void queue_text(const std::shared_ptr<StreamSink>& sink, std::string text);
  void queue_frame(const std::shared_ptr<StreamSink>& sink, const nlohmann::json& event, const StreamFrame& frame);
  void queue_finish(const std::shared_ptr<StreamSink>& sink);
  void queue_hello(const std::shared_ptr<StreamSink>& sink, const JobRecord& job, bool follow,
                   const std::vector<StreamFrame>& frames, int patches_total, int revision);
  /// The live sinks of a stream; drops the gone ones.
  std::vector<std::shared_ptr<StreamSink>> sinks_of(LiveStream& s);
  void broadcast(LiveStream& s, const nlohmann::json& event);
  void broadcast_frame(LiveStream& s, const StreamFrame& frame);
  void add_follower(const std::string& job_id, const std::shared_ptr<StreamSink>& sink, int revision);
  /// Hands the queued messages to their sinks in order, without the lock, one thread at a time
  /// (a caller waits while another thread hands over messages queued before its own).
  void deliver();

  std::mutex mu_;
  std::map<std::string, LiveStream> live_;
  std::map<std::string, Followers> followers_;
  std::deque<Outgoing> outbox_;
  uint64_t queued_ = 0, delivered_ = 0;  ///< messages queued / handed to sinks since start
  bool delivering_ = false;
  std::condition_variable delivered_cv_;
};

}  // namespace polymorph::server
