#include "metrics.h"

#include <sstream>

namespace polymorph::server {

void Metrics::observe_request(const std::string& method, unsigned status, double ms) {
  std::lock_guard<std::mutex> lock(mu_);
  ++requests_[{method, status}];
  request_ms_sum_ += ms;
  ++request_count_;
}

void Metrics::set_node(std::string node, std::string store, std::string role) {
  std::lock_guard<std::mutex> lock(mu_);
  node_ = std::move(node);
  store_ = std::move(store);
  role_ = std::move(role);
}

void Metrics::set_database_probe(std::function<bool()> up) {
  std::lock_guard<std::mutex> lock(mu_);
  database_up_ = std::move(up);
}

void Metrics::observe_stage(const std::string& stage, double ms) {
  std::lock_guard<std::mutex> lock(mu_);
  auto& s = stages_[stage];
  s.first += ms;
  ++s.second;
}

std::string Metrics::render(const std::map<std::string, long>& jobs_by_state, size_t queue_depth,
                            size_t queue_capacity, size_t jobs_waiting) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::ostringstream o;
  o << "# HELP polymorphd_requests_total HTTP requests answered.\n# TYPE polymorphd_requests_total counter\n";
  for (const auto& [k, n] : requests_)
    o << "polymorphd_requests_total{method=\"" << k.first << "\",status=\"" << k.second << "\"} " << n << '\n';
  o << "# HELP polymorphd_request_duration_ms Time to answer a request.\n# TYPE polymorphd_request_duration_ms summary\n";
  o << "polymorphd_request_duration_ms_sum " << request_ms_sum_ << "\npolymorphd_request_duration_ms_count " << request_count_ << '\n';
  o << "# HELP polymorphd_jobs Jobs by state.\n# TYPE polymorphd_jobs gauge\n";
  for (const auto& [state, n] : jobs_by_state) o << "polymorphd_jobs{state=\"" << state << "\"} " << n << '\n';
  o << "# HELP polymorphd_queue_depth Request tasks waiting for a worker.\n# TYPE polymorphd_queue_depth gauge\n";
  o << "polymorphd_queue_depth " << queue_depth << '\n';
  o << "# HELP polymorphd_queue_capacity Request tasks that may wait before 503.\n# TYPE polymorphd_queue_capacity gauge\n";
  o << "polymorphd_queue_capacity " << queue_capacity << '\n';
  o << "# HELP polymorphd_jobs_waiting Jobs queued for a job worker.\n# TYPE polymorphd_jobs_waiting gauge\n";
  o << "polymorphd_jobs_waiting " << jobs_waiting << '\n';
  o << "# HELP polymorphd_stage_duration_ms Time spent per pipeline stage.\n# TYPE polymorphd_stage_duration_ms summary\n";
  for (const auto& [stage, s] : stages_) {
    o << "polymorphd_stage_duration_ms_sum{stage=\"" << stage << "\"} " << s.first << '\n';
    o << "polymorphd_stage_duration_ms_count{stage=\"" << stage << "\"} " << s.second << '\n';
  }
  o << "# HELP polymorphd_ws_connections Open WebSocket streams.\n# TYPE polymorphd_ws_connections gauge\n";
  o << "polymorphd_ws_connections " << ws_connections_.load() << '\n';
  auto label = [](std::string v) {
    std::string out;
    for (char c : v) out += c == '"' || c == '\\' ? std::string("\\") + c : c == '\n' ? std::string("\\n") : std::string(1, c);
    return out;
  };
  o << "# HELP polymorphd_node_info This node: its --node-id (empty with SQLite), store and --role.\n# TYPE polymorphd_node_info gauge\n";
  o << "polymorphd_node_info{node=\"" << label(node_) << "\",store=\"" << store_ << "\",role=\"" << role_ << "\"} 1\n";
  if (database_up_) {
    o << "# HELP polymorphd_database_up The database answered this node's last query (0: down, reconnecting).\n# TYPE polymorphd_database_up gauge\n";
    o << "polymorphd_database_up " << (database_up_() ? 1 : 0) << '\n';
  }
  return o.str();
}

}  // namespace polymorph::server
