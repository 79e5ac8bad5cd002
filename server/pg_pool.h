#pragma once
// A bounded set of PostgreSQL connections shared by a node's threads. A connection that broke is
// dropped and a new one made on the next use; while the database is down, callers fail fast
// (no connect attempt) until a retry time that backs off from 0.25 s to 5 s.

#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "pg_conn.h"

namespace polymorph::server::pg {

class Pool {
 public:
  /// `setup`: SQL run on every new connection (session settings).
  Pool(std::string url, size_t max_connections, std::string setup = "");
  Pool(const Pool&) = delete;
  Pool& operator=(const Pool&) = delete;

  /// Runs fn on a connection of the pool (waiting for one when all are in use).
  /// \throw PgError; a lost connection is dropped, and while the database stays unreachable
  /// later calls throw at once (connection_lost) until the retry time.
  void run(const std::function<void(Connection&)>& fn);

  /// The last use of the database worked (false from a lost connection until one works again).
  bool up() const;
  /// Seconds a caller should wait before trying again (for Retry-After).
  int retry_after_s() const;
  const std::string& url() const { return url_; }

 private:
  std::unique_ptr<Connection> take();
  void give_back(std::unique_ptr<Connection> c);
  void note_lost(const PgError& e);

  const std::string url_;
  const size_t max_;
  const std::string setup_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<Connection>> idle_;
  size_t in_use_ = 0;
  bool up_ = true;
  double retry_at_ms_ = 0;   ///< steady ms before which no new connection is tried
  double backoff_ms_ = 0;    ///< current backoff (0 while up)
  std::string last_error_;
};

}  // namespace polymorph::server::pg
