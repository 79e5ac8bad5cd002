#include "pg_pool.h"

#include <algorithm>
#include <cmath>

#include "util.h"

namespace polymorph::server::pg {

Pool::Pool(std::string url, size_t max_connections, std::string setup)
    : url_(std::move(url)), max_(std::max<size_t>(1, max_connections)), setup_(std::move(setup)) {}

std::unique_ptr<Connection> Pool::take() {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait(lock, [&] { return !idle_.empty() || in_use_ < max_; });
  while (!idle_.empty()) {
    auto c = std::move(idle_.back());
    idle_.pop_back();
    // After a restart of the database its old connections are closed: make a new one instead
    // of failing the caller's first statement.
    if (c->closed_by_server()) continue;
    ++in_use_;
    return c;
  }
  if (!up_ && steady_ms() < retry_at_ms_)
    throw PgError("cannot reach the database " + redact_url(url_) + ": " + last_error_, "", true);
  ++in_use_;
  lock.unlock();
  try {
    auto c = std::make_unique<Connection>(url_);
    if (!setup_.empty()) c->exec_script(setup_);
    return c;
  } catch (const PgError& e) {
    lock.lock();
    --in_use_;
    lock.unlock();
    cv_.notify_one();
    note_lost(e);
    throw;
  }
}

void Pool::give_back(std::unique_ptr<Connection> c) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    --in_use_;
    if (c && c->ok()) idle_.push_back(std::move(c));
  }
  cv_.notify_one();
}

void Pool::note_lost(const PgError& e) {
  std::lock_guard<std::mutex> lock(mu_);
  up_ = false;
  backoff_ms_ = std::clamp(backoff_ms_ * 2, 250.0, 5000.0);
  retry_at_ms_ = steady_ms() + backoff_ms_;
  last_error_ = e.what();
  // Connections opened before the loss are likely broken too: drop the idle ones.
  idle_.clear();
}

void Pool::run(const std::function<void(Connection&)>& fn) {
  std::unique_ptr<Connection> c = take();
  try {
    fn(*c);
  } catch (const PgError& e) {
    const bool lost = e.connection_lost() || !c->ok();
    if (lost) c.reset();
    give_back(std::move(c));
    if (lost) note_lost(e);
    throw;
  } catch (...) {
    give_back(std::move(c));
    throw;
  }
  give_back(std::move(c));
  std::lock_guard<std::mutex> lock(mu_);
  up_ = true;
  backoff_ms_ = 0;
}

bool Pool::up() const {
  std::lock_guard<std::mutex> lock(mu_);
  return up_;
}

int Pool::retry_after_s() const {
  std::lock_guard<std::mutex> lock(mu_);
  return std::max(1, static_cast<int>(std::ceil(std::max(0.0, retry_at_ms_ - steady_ms()) / 1000.0)) + 1);
}

}  // namespace polymorph::server::pg
