#pragma once
// The streams of a node on PostgreSQL: every job's stream is fed from the database, whichever
// node runs the job (this one too), so a WebSocket client on any node gets every frame.
//
// One thread owns the followed jobs and is the only one that feeds the hub for them. It wakes
// on notifications (pg_job_board.cpp hands them over: polymorph_frames {job, revision, seq},
// polymorph_jobs {job, event}) and polls every followed job twice a second as well, reading the
// frames after the last seq it has (seqs of a job are allocated under its row lock, so commit
// order and seq agree: a lost notification or a reconnect leaves no gap and no duplicate).
// Subscribing is handed to that thread too, which keeps the database off the I/O threads.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "store.h"

namespace polymorph::server {

class PgStore;
class StreamHub;
class StreamSink;

class PgStreamFeed {
 public:
  PgStreamFeed(PgStore& store, StreamHub& hub);
  ~PgStreamFeed();
  void start();
  void stop();

  /// JobManager::subscribe, done on the feed's thread: true (a job that is not found gets a
  /// `failed` event with not_found; a database that is down, one with unavailable).
  bool subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow);
  /// Something of the job changed (a notification): look at it soon.
  void poke(const std::string& id);
  /// Look at every followed job (after a reconnect of the LISTEN connection).
  void poke_all();
  /// A progress event of the job's attempt, for its live stream.
  void progress(const std::string& id, int attempt, nlohmann::json event);

 private:
  struct Pending {
    std::string id;
    std::shared_ptr<StreamSink> sink;
    bool follow = false;
  };
  /// A job whose stream this node serves.
  struct Followed {
    bool live = false;     ///< queued or running: the hub has its live stream
    int attempt = 0;       ///< the attempt whose previews the live stream has
    int64_t last_seq = 0;  ///< frames up to here are in the hub
    int revision = 0;      ///< done: newest revision its followers were given
    JobRecord rec;
  };

  void loop();
  void attach(const Pending& p);
  void attach_finished(const Pending& p, const JobRecord& rec);
  /// Reads the job and its new frames and hands the changes to the hub.
  void refresh(const std::string& id);
  void refresh_live(const std::string& id, Followed& f, const JobRecord& rec);
  void refresh_done(const std::string& id, Followed& f, const JobRecord& rec);

  PgStore& store_;
  StreamHub& hub_;

  std::mutex mu_;  ///< guards what other threads hand over (below), never held during I/O
  std::condition_variable cv_;
  std::deque<Pending> pending_;
  std::set<std::string> dirty_;
  bool all_dirty_ = false;
  std::deque<std::tuple<std::string, int, nlohmann::json>> progress_;
  bool stop_ = false;

  std::map<std::string, Followed> followed_;  ///< the feed thread's only
  std::thread thread_;
};

}  // namespace polymorph::server
