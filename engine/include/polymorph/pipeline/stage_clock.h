#pragma once
// Wall and CPU time of a stage, for the stats' "timings_ms" and "cpu_ms" (every front end and
// every pipeline stage measures the same way). CPU time is the whole process's (all threads): on
// a shared machine a stage's wall time includes waiting for a core, its CPU time does not.

#include <chrono>
#include <string>

#include <time.h>

#include <nlohmann/json.hpp>

namespace polymorph::pipeline {

/// CPU time of the whole process (all threads) in ms.
inline double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

/// Started when made; record() writes the elapsed wall and CPU ms under `stage`.
struct StageClock {
  std::chrono::steady_clock::time_point wall = std::chrono::steady_clock::now();
  double cpu = process_cpu_ms();
  double wall_ms() const { return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - wall).count(); }
  double cpu_ms() const { return process_cpu_ms() - cpu; }
  void record(nlohmann::json& stats, const std::string& stage) const {
    stats["timings_ms"][stage] = wall_ms();
    stats["cpu_ms"][stage] = cpu_ms();
  }
};

}  // namespace polymorph::pipeline
