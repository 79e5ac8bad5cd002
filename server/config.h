#pragma once
// Command-line settings of polymorphd, with their defaults.

#include <cstddef>
#include <string>
#include <vector>

namespace polymorph::server {

struct ServerConfig {
  std::string bind = "127.0.0.1";
  int port = 8080;                       ///< 0: any free port (printed at start)
  std::string data_dir = "polymorph-data";
  std::string static_dir;                ///< web client files; empty: <exe>/../../web_client/dist if present
  std::string token;                     ///< bearer token for /api; empty: no auth
  int io_threads = 2;
  int workers = 2;                       ///< request geometry pool (uploads, paths, decompose, trajectories)
  int job_workers = 1;                   ///< morph jobs running at once
  size_t queue_capacity = 32;            ///< waiting request tasks before 503
  size_t max_queued_jobs = 64;           ///< waiting jobs before 503
  size_t body_limit = 64u << 20;         ///< request body bytes (413 above)
  size_t max_faces = 2'000'000;          ///< faces per uploaded mesh (413 above)
  int max_jobs_per_client = 4;           ///< queued + running jobs per remote address (429 above)
  int request_timeout_s = 30;            ///< reading a request / writing a response
  int work_timeout_s = 120;              ///< a request's geometry work (408 when it waits/takes longer)
  int ws_idle_timeout_s = 60;            ///< WebSocket without traffic from the client
  size_t ws_queue_limit = 64u << 20;     ///< bytes waiting to be sent on one WebSocket (close 1008 above)
  int engine_threads = 2;                 ///< the engine's thread budget per job (PipelineOptions::threads)
  std::string align = "vertices";        ///< alignment of the patch maps before the overlay: vertices | none
  size_t stream_batch_points = 4096;     ///< small patches share a stream frame up to this many points (0: one patch per frame)
  bool log = true;                       ///< one line per request on stderr
  // Scaling out (PostgreSQL: docs/ARCHITECTURE.md, "Scaling out")
  std::string database;                  ///< postgresql://... (or POLYMORPH_DATABASE_URL); empty: SQLite in data_dir
  std::string role = "all";              ///< all | api (HTTP + WebSocket) | worker (runs jobs); needs `database`
  std::string node_id;                   ///< this node in job records and /metrics; empty: host:pid
  int max_attempts = 3;                  ///< runs of a job whose worker was lost before it fails
  int lease_s = 30;                      ///< a running job's lease (renewed every lease_s / 3)
  int test_frame_delay_ms = 0;           ///< tests only: each stream frame of a run waits this long
};

struct UsageError {
  std::string message;
};

/// Parses polymorphd's arguments. \throw UsageError for unknown flags or bad values.
ServerConfig parse_config(const std::vector<std::string>& args);
/// Fills what the environment gives (`database` from POLYMORPH_DATABASE_URL when no
/// --database) and checks the settings that depend on each other (a role other than `all`
/// needs a database; the URL must parse). \throw UsageError.
void finish_config(ServerConfig& cfg);
std::string usage_text();

}  // namespace polymorph::server
