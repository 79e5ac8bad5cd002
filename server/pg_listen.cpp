#include "pg_listen.h"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <iostream>

#include "pg_conn.h"

namespace polymorph::server::pg {

Listener::Listener(std::string url, std::vector<std::string> channels, Handler on_notify, std::function<void()> on_reconnect)
    : url_(std::move(url)), channels_(std::move(channels)), on_notify_(std::move(on_notify)), on_reconnect_(std::move(on_reconnect)) {
  if (::pipe2(wake_, O_CLOEXEC | O_NONBLOCK) != 0) wake_[0] = wake_[1] = -1;
}

Listener::~Listener() {
  stop();
  for (int fd : wake_)
    if (fd >= 0) ::close(fd);
}

void Listener::start() {
  stop_ = false;
  thread_ = std::thread([this] { loop(); });
}

void Listener::stop() {
  stop_ = true;
  if (wake_[1] >= 0) {
    const char b = 1;
    [[maybe_unused]] ssize_t n = ::write(wake_[1], &b, 1);
  }
  if (thread_.joinable()) thread_.join();
}

void Listener::pause(int ms) {
  pollfd p{wake_[0], POLLIN, 0};
  ::poll(&p, 1, ms);
}

void Listener::loop() {
  double backoff_ms = 0;
  while (!stop_) {
    try {
      Connection c(url_);
      for (const std::string& ch : channels_) c.exec_script("LISTEN " + ch);
      connected_ = true;
      if (backoff_ms > 0) std::cerr << "polymorphd: database reachable again; listening\n";
      backoff_ms = 0;
      on_reconnect_();
      while (!stop_) {
        pollfd p[2] = {{c.socket(), POLLIN, 0}, {wake_[0], POLLIN, 0}};
        // A dead peer without a FIN (a stopped host) shows as silence: check it every few seconds.
        if (::poll(p, 2, 2000) == 0) c.exec("SELECT 1");
        for (const Notification& x : c.notifications()) on_notify_(x.channel, x.payload);
      }
    } catch (const std::exception& e) {
      connected_ = false;
      if (stop_) break;
      if (backoff_ms == 0) std::cerr << "polymorphd: LISTEN connection lost (" << e.what() << "); reconnecting with backoff\n";
      backoff_ms = std::clamp(backoff_ms * 2, 250.0, 5000.0);
      pause(static_cast<int>(backoff_ms));
    }
  }
  connected_ = false;
}

}  // namespace polymorph::server::pg
