// Three polymorphd nodes on one PostgreSQL database, 30 jobs over real HTTP. A WebSocket client
// on node 1 follows a job that node 2 runs; node 3 is killed (-9) while it runs a job; node 2
// is stopped (SIGSTOP) while it runs one, past its lease, and continued. Afterwards every job is
// done exactly once (one result per revision; the jobs of the killed and the stopped node ran
// again: attempt >= 2), none is left running, and the followed stream's frames are result.drc's.
//
// Jobs are made slow enough to be caught mid-run only by the test knob
// --test-frame-delay-ms (each stream frame of a run waits that long; server/config.h).

#include <gtest/gtest.h>

#include <algorithm>
#include <csignal>
#include <set>
#include <thread>

#include "harness.h"
#include "pg_conn.h"
#include "util.h"

namespace pg = polymorph::server::pg;
namespace pt = polymorph::test;
using nlohmann::json;

namespace {

struct IgnoreSigpipe {
  IgnoreSigpipe() { std::signal(SIGPIPE, SIG_IGN); }
} ignore_sigpipe;

const std::string kData = POLYMORPH_SHARED_DATA;
const int kJobs = 30;
const int kLeaseS = 2;

double now_ms() { return polymorph::server::steady_ms(); }

std::string upload(int port, const std::string& path, const std::string& name) {
  auto a = pt::http_call(port, pt::http::verb::post, "/api/v1/meshes?name=" + name, pt::read_bytes(path), "model/obj");
  if (a.status != 201) throw std::runtime_error("upload " + name + ": " + a.body);
  return a.json()["id"];
}

/// Rows of the jobs table: id -> (state, attempt, owner).
struct Row {
  std::string state, owner;
  int attempt = 0;
};
std::map<std::string, Row> job_rows(pg::Connection& c) {
  std::map<std::string, Row> out;
  pg::Result r = c.exec("SELECT id, state, attempt, COALESCE(owner, '') FROM jobs");
  for (int i = 0; i < r.rows(); ++i) out[r.str(i, 0)] = {r.str(i, 1), r.str(i, 3), r.i32(i, 2)};
  return out;
}

/// Waits for a job that `node` is running, well before its end (fewer than half its patches).
std::string running_on(pg::Connection& c, const std::string& node, int seconds = 60) {
  const double until = now_ms() + seconds * 1000.0;
  while (now_ms() < until) {
    pg::Result r = c.exec("SELECT id FROM jobs WHERE state = 'running' AND owner = $1 AND patches_done * 2 < GREATEST(patches_total, 1) "
                          "ORDER BY seq LIMIT 1",
                          pg::Params().add(node));
    if (r.rows() > 0) return r.str(0, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return "";
}

/// What a stream client got: every text event and the newest frame of each patch.
struct Followed {
  std::vector<json> events;
  std::map<int, std::string> frame_of_patch;  ///< whole binary message (envelope + payload)
  std::map<int, pt::Frame> parsed;
  int frames = 0;
  std::string error;
};

Followed follow(int port, const std::string& id) {
  Followed f;
  try {
    pt::WsClient ws(port, "/api/v1/jobs/" + id + "/stream");
    ws.set_timeout(120);
    json pending;
    pt::WsMessage m;
    while (ws.read(m)) {
      if (m.text) {
        f.events.push_back(json::parse(m.data));
        if (f.events.back()["type"] == "patch") pending = f.events.back();
        continue;
      }
      ++f.frames;
      auto frames = pt::parse_frames(m.data);
      if (frames.size() != 1 || pending.is_null()) throw std::runtime_error("a binary frame without its patch event");
      for (int p : pending["patches"].get<std::vector<int>>())
        if (!f.parsed.count(p) || frames[0].revision >= f.parsed[p].revision) {
          f.parsed[p] = frames[0];
          f.frame_of_patch[p] = m.data;
        }
      pending = nullptr;
    }
  } catch (const std::exception& e) {
    f.error = e.what();
  }
  return f;
}

}  // namespace

TEST(PgCluster, ThreeNodesKillAndStallEveryJobDoneOnce) {
  pt::TempDir dir;
  const std::string db = pt::pg_database_for(dir.path() + "/cluster");
  auto node = [&](int k) {
    return std::make_unique<pt::Daemon>(
        dir.path() + "/node" + std::to_string(k),
        std::vector<std::string>{"--database", db, "--node-id", "node" + std::to_string(k), "--lease-seconds", std::to_string(kLeaseS),
                                 "--job-workers", "2", "--engine-threads", "1", "--stream-batch-points", "0",
                                 "--test-frame-delay-ms", "80", "--max-jobs-per-client", "100", "--max-queued-jobs", "100",
                                 "--quiet"});
  };
  auto n1 = node(1), n2 = node(2), n3 = node(3);
  const int ports[3] = {n1->port(), n2->port(), n3->port()};
  pg::Connection c(db);

  const std::string spot = upload(ports[0], kData + "/genus0/small/spot_dec300.obj", "spot");
  const std::string blub = upload(ports[1], kData + "/genus0/small/blub_dec300.obj", "blub");
  const json features = json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"));
  std::vector<std::string> ids;
  for (int i = 0; i < kJobs; ++i) {
    auto a = pt::post_json(ports[i % 3], "/api/v1/jobs", {{"mesh_a", spot}, {"mesh_b", blub}, {"features", features}});
    ASSERT_EQ(a.status, 202u) << a.body;
    ids.push_back(a.json()["id"]);
  }
  const double t0 = now_ms();

  // A WebSocket client on node 1 follows a job that node 2 runs, to its end.
  const std::string streamed = running_on(c, "node2");
  ASSERT_FALSE(streamed.empty()) << "node 2 ran no job";
  Followed got = follow(ports[0], streamed);
  ASSERT_TRUE(got.error.empty()) << got.error;

  // Node 3 dies while it runs a job.
  ASSERT_FALSE(running_on(c, "node3").empty()) << "node 3 ran no job";
  n3->kill9();
  std::set<std::string> killed;
  for (const auto& [id, r] : job_rows(c))
    if (r.state == "running" && r.owner == "node3") killed.insert(id);
  ASSERT_FALSE(killed.empty());

  // Node 2 stalls while it runs a job, past its lease: another node runs the job again meanwhile.
  ASSERT_FALSE(running_on(c, "node2").empty()) << "node 2 ran no second job";
  n2->signal(SIGSTOP);
  std::set<std::string> stalled;
  for (const auto& [id, r] : job_rows(c))
    if (r.state == "running" && r.owner == "node2") stalled.insert(id);
  ASSERT_FALSE(stalled.empty());
  const double stop_at = now_ms();
  bool taken_over = false;
  while (!taken_over && now_ms() - stop_at < 60000) {
    auto rows = job_rows(c);
    taken_over = std::all_of(stalled.begin(), stalled.end(), [&](const std::string& id) { return rows[id].attempt >= 2; });
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_TRUE(taken_over) << "the stalled node's jobs did not run again";
  EXPECT_GT(now_ms() - stop_at, kLeaseS * 1000.0) << "taken over before the lease ran out";
  n2->signal(SIGCONT);

  // Every job ends.
  std::map<std::string, Row> rows;
  for (double until = now_ms() + 180000; now_ms() < until;) {
    rows = job_rows(c);
    if (std::all_of(rows.begin(), rows.end(), [](const auto& r) { return r.second.state != "queued" && r.second.state != "running"; }))
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::printf("30 jobs on 3 nodes (one killed, one stalled past its %d s lease): %.1f s\n", kLeaseS, (now_ms() - t0) / 1000.0);

  ASSERT_EQ(rows.size(), static_cast<size_t>(kJobs));
  for (const std::string& id : ids) {
    EXPECT_EQ(rows[id].state, "done") << id;
    EXPECT_LE(rows[id].attempt, 3) << id;
  }
  for (const std::string& id : killed) EXPECT_GE(rows[id].attempt, 2) << "killed on node 3: " << id;
  for (const std::string& id : stalled) EXPECT_GE(rows[id].attempt, 2) << "stalled on node 2: " << id;
  // Exactly one result each, revision 1, and its frames once.
  pg::Result revs = c.exec("SELECT job_id, count(*), min(revision), max(revision) FROM revisions GROUP BY job_id");
  EXPECT_EQ(revs.rows(), kJobs);
  for (int i = 0; i < revs.rows(); ++i) {
    EXPECT_EQ(revs.i32(i, 1), 1) << revs.str(i, 0);
    EXPECT_EQ(revs.i32(i, 2), 1) << revs.str(i, 0);
  }
  EXPECT_EQ(c.exec("SELECT count(*) FROM frames WHERE revision = 0").i32(0, 0), 0) << "previews left behind";
  EXPECT_EQ(c.exec("SELECT count(*) FROM (SELECT job_id, patch FROM frames GROUP BY job_id, patch HAVING count(*) > 1) d").i32(0, 0), 0);

  // The followed job: run on node 2, streamed through node 1, every frame as result.drc has it.
  auto job = pt::get(ports[0], "/api/v1/jobs/" + streamed).json();
  EXPECT_EQ(job["state"], "done");
  EXPECT_EQ(job["node"], "node2");
  ASSERT_FALSE(got.events.empty());
  EXPECT_EQ(got.events.front()["type"], "hello");
  EXPECT_EQ(got.events.back()["type"], "done") << got.events.back().dump();
  auto drc = pt::get(ports[0], "/api/v1/jobs/" + streamed + "/result.drc");
  ASSERT_EQ(drc.status, 200u);
  const auto frames = pt::parse_frames(drc.body);
  ASSERT_FALSE(frames.empty());
  const int total = frames.front().patches_total;
  EXPECT_EQ(static_cast<int>(got.parsed.size()), total) << "patches streamed";
  size_t at = 0;
  for (const auto& f : frames) {
    const size_t size = 24 + f.payload.size();  // envelope (proto/stream-frames.md) + payload
    const std::string whole = drc.body.substr(at, size);
    at += size;
    ASSERT_TRUE(got.parsed.count(f.patch)) << "patch " << f.patch << " never streamed";
    EXPECT_EQ(got.parsed[f.patch].payload, f.payload) << "patch " << f.patch;
    // A final frame whose payload a preview had already is not sent again (the preview has
    // revision 0 in its envelope); every other one is result.drc's frame byte for byte.
    if (got.parsed[f.patch].revision == 1) {
      EXPECT_EQ(got.frame_of_patch[f.patch], whole) << "patch " << f.patch;
    }
  }
  EXPECT_EQ(at, drc.body.size());

  // The stalled node found out when it came back, and wrote nothing more of its lost run.
  const std::string log2 = n2->log_text();
  EXPECT_NE(log2.find("another run"), std::string::npos) << log2;

    // The nodes that are left still answer.
  EXPECT_EQ(pt::get(ports[1], "/healthz").status, 200u);
  EXPECT_NE(pt::get(ports[0], "/metrics").body.find("polymorphd_node_info{node=\"node1\""), std::string::npos);
}
