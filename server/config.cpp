#include "config.h"

#include <cstdlib>
#include <functional>
#include <map>

#include "pg_conn.h"

namespace polymorph::server {

std::string usage_text() {
  return R"(polymorphd: REST + WebSocket morphing service

usage: polymorphd [options]
  --bind ADDR              listen address (default 127.0.0.1)
  --port N                 TCP port, 0 = any free port (default 8080)
  --data-dir DIR           store folder: SQLite database + blobs (default ./polymorph-data)
  --static-dir DIR         web client files served at / (default web_client/dist of the source tree)
  --token T                require "Authorization: Bearer T" on every /api route
  --io-threads N           I/O threads (default 2)
  --workers N              geometry worker threads for requests (default 2)
  --job-workers N          morph jobs running at once (default 1)
  --queue N                waiting request tasks before 503 (default 32)
  --max-queued-jobs N      waiting jobs before 503 (default 64)
  --body-limit BYTES       request body limit, 413 above (default 67108864)
  --max-faces N            faces per uploaded mesh, 413 above (default 2000000)
  --max-jobs-per-client N  queued + running jobs per client address, 429 above (default 4)
  --request-timeout S      seconds to read a request or write a response (default 30)
  --work-timeout S         seconds a request may wait for and run its geometry work (default 120)
  --ws-idle-timeout S      seconds a WebSocket may stay silent (default 60)
  --ws-queue-limit BYTES   bytes waiting to be sent to one WebSocket client; a slower reader
                           is closed with 1008 (default 67108864)
  --engine-threads N       threads one job's engine stages use (default 2, as polymorph morph
                           --threads); jobs running at once each use this many
  --align METHOD           alignment of the two patch maps before the overlay: vertices
                           (default, as polymorph morph) or none
  --stream-batch-points N  finished patches share one Draco stream frame while it holds at
                           most N points; a bigger patch is sent alone at once; 0 = one patch
                           per frame (default 4096, as polymorph morph --draco)
  --quiet                  no request log

scaling out (several nodes on one PostgreSQL; README "Scaling out"):
  --database URL           keep records, the job queue and blobs in PostgreSQL:
                           postgresql://user:password@host:port/db (or POLYMORPH_DATABASE_URL);
                           --data-dir then holds this node's blob cache. Without it: SQLite
                           and a blob folder in --data-dir, one node
  --role ROLE              all (default): API and jobs; api: HTTP, WebSocket and the page, no
                           jobs; worker: runs jobs, serves only /healthz and /metrics
  --node-id NAME           this node in job records and /metrics (default host:pid)
  --max-attempts N         runs of a job whose node died or stalled before the job fails
                           (default 3)
  --lease-seconds S        a running job's lease: renewed every S/3 s; a job whose lease runs
                           out goes back to the queue (default 30)
  --test-frame-delay-ms N  tests only: every stream frame of a job waits N ms, so that a test
                           can stop a node while it runs a job (default 0)
)";
}

ServerConfig parse_config(const std::vector<std::string>& args) {
  ServerConfig c;
  auto to_long = [](const std::string& flag, const std::string& v, long lo, long hi) {
    char* end = nullptr;
    long x = std::strtol(v.c_str(), &end, 10);
    if (v.empty() || *end != '\0' || x < lo || x > hi)
      throw UsageError{"option " + flag + " needs an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + v + "'"};
    return x;
  };
  std::map<std::string, std::function<void(const std::string&, const std::string&)>> flags = {
      {"--bind", [&](auto&, auto& v) { c.bind = v; }},
      {"--port", [&](auto& f, auto& v) { c.port = static_cast<int>(to_long(f, v, 0, 65535)); }},
      {"--data-dir", [&](auto&, auto& v) { c.data_dir = v; }},
      {"--static-dir", [&](auto&, auto& v) { c.static_dir = v; }},
      {"--token", [&](auto&, auto& v) { c.token = v; }},
      {"--io-threads", [&](auto& f, auto& v) { c.io_threads = static_cast<int>(to_long(f, v, 1, 64)); }},
      {"--workers", [&](auto& f, auto& v) { c.workers = static_cast<int>(to_long(f, v, 1, 256)); }},
      {"--job-workers", [&](auto& f, auto& v) { c.job_workers = static_cast<int>(to_long(f, v, 1, 64)); }},
      {"--queue", [&](auto& f, auto& v) { c.queue_capacity = static_cast<size_t>(to_long(f, v, 1, 100000)); }},
      {"--max-queued-jobs", [&](auto& f, auto& v) { c.max_queued_jobs = static_cast<size_t>(to_long(f, v, 1, 100000)); }},
      {"--body-limit", [&](auto& f, auto& v) { c.body_limit = static_cast<size_t>(to_long(f, v, 1024, 1L << 34)); }},
      {"--max-faces", [&](auto& f, auto& v) { c.max_faces = static_cast<size_t>(to_long(f, v, 1, 1L << 31)); }},
      {"--max-jobs-per-client", [&](auto& f, auto& v) { c.max_jobs_per_client = static_cast<int>(to_long(f, v, 1, 100000)); }},
      {"--request-timeout", [&](auto& f, auto& v) { c.request_timeout_s = static_cast<int>(to_long(f, v, 1, 86400)); }},
      {"--work-timeout", [&](auto& f, auto& v) { c.work_timeout_s = static_cast<int>(to_long(f, v, 1, 86400)); }},
      {"--ws-idle-timeout", [&](auto& f, auto& v) { c.ws_idle_timeout_s = static_cast<int>(to_long(f, v, 1, 86400)); }},
      {"--engine-threads", [&](auto& f, auto& v) { c.engine_threads = static_cast<int>(to_long(f, v, 1, 64)); }},
      {"--align", [&](auto& f, auto& v) {
         if (v != "vertices" && v != "none") throw UsageError{"option " + f + " needs vertices or none, got '" + v + "'"};
         c.align = v;
       }},
      {"--stream-batch-points", [&](auto& f, auto& v) { c.stream_batch_points = static_cast<size_t>(to_long(f, v, 0, 1L << 30)); }},
      {"--ws-queue-limit", [&](auto& f, auto& v) { c.ws_queue_limit = static_cast<size_t>(to_long(f, v, 1024, 1L << 34)); }},
      {"--database", [&](auto&, auto& v) { c.database = v; }},
      {"--role", [&](auto& f, auto& v) {
         if (v != "all" && v != "api" && v != "worker") throw UsageError{"option " + f + " needs all, api or worker, got '" + v + "'"};
         c.role = v;
       }},
      {"--node-id", [&](auto& f, auto& v) {
         if (v.empty() || v.size() > 200) throw UsageError{"option " + f + " needs a name of 1 to 200 characters"};
         c.node_id = v;
       }},
      {"--max-attempts", [&](auto& f, auto& v) { c.max_attempts = static_cast<int>(to_long(f, v, 1, 1000)); }},
      {"--lease-seconds", [&](auto& f, auto& v) { c.lease_s = static_cast<int>(to_long(f, v, 2, 86400)); }},
      {"--test-frame-delay-ms", [&](auto& f, auto& v) { c.test_frame_delay_ms = static_cast<int>(to_long(f, v, 0, 60000)); }},
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--quiet") {
      c.log = false;
      continue;
    }
    auto it = flags.find(a);
    if (it == flags.end()) throw UsageError{"unknown option " + a};
    if (i + 1 >= args.size()) throw UsageError{"option " + a + " needs a value"};
    it->second(a, args[++i]);
  }
  return c;
}

void finish_config(ServerConfig& c) {
  if (c.database.empty())
    if (const char* env = std::getenv("POLYMORPH_DATABASE_URL")) c.database = env;
  if (c.database.empty()) {
    if (c.role != "all") throw UsageError{"--role " + c.role + " needs --database (several nodes share a PostgreSQL database)"};
    return;
  }
  try {
    pg::check_url(c.database);
  } catch (const pg::PgError& e) {
    throw UsageError{e.what()};
  }
}

}  // namespace polymorph::server
