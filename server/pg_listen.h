#pragma once
// The one LISTEN connection of a node: a thread that waits on its socket and hands every
// notification to the handler; when the connection breaks it reconnects with backoff (0.25 s
// to 5 s) and calls on_reconnect, since notifications sent meanwhile are lost (the consumers
// poll as well, so a lost one only delays them).

#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace polymorph::server::pg {

class Listener {
 public:
  using Handler = std::function<void(const std::string& channel, const std::string& payload)>;
  Listener(std::string url, std::vector<std::string> channels, Handler on_notify, std::function<void()> on_reconnect);
  ~Listener();
  Listener(const Listener&) = delete;
  Listener& operator=(const Listener&) = delete;

  void start();
  void stop();
  /// LISTEN is in place.
  bool connected() const { return connected_.load(); }

 private:
  void loop();
  /// Waits up to ms or until stop().
  void pause(int ms);

  const std::string url_;
  const std::vector<std::string> channels_;
  Handler on_notify_;
  std::function<void()> on_reconnect_;
  std::atomic<bool> stop_{false}, connected_{false};
  int wake_[2] = {-1, -1};  ///< self-pipe: stop() writes, the loop's poll wakes
  std::thread thread_;
};

}  // namespace polymorph::server::pg
