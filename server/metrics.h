#pragma once
// Counters behind GET /metrics (Prometheus text exposition format 0.0.4).

#include <atomic>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace polymorph::server {

class Metrics {
 public:
  void observe_request(const std::string& method, unsigned status, double ms);
  void observe_stage(const std::string& stage, double ms);
  void ws_opened() { ++ws_connections_; }
  void ws_closed() { --ws_connections_; }
  /// This node (--node-id), its store and role, rendered as polymorphd_node_info.
  void set_node(std::string node, std::string store, std::string role);
  /// With a database: whether it answered last time, rendered as polymorphd_database_up.
  void set_database_probe(std::function<bool()> up);

  /// Renders every metric; the caller adds the gauges it owns (jobs by state, queue depth).
  std::string render(const std::map<std::string, long>& jobs_by_state, size_t queue_depth,
                     size_t queue_capacity, size_t jobs_waiting) const;

 private:
  mutable std::mutex mu_;
  std::map<std::pair<std::string, unsigned>, unsigned long> requests_;
  double request_ms_sum_ = 0;
  unsigned long request_count_ = 0;
  std::map<std::string, std::pair<double, unsigned long>> stages_;
  std::atomic<long> ws_connections_{0};
  std::string node_, store_ = "sqlite", role_ = "all";
  std::function<bool()> database_up_;
};

}  // namespace polymorph::server
