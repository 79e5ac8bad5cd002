// polymorphd on PostgreSQL: the libpq wrappers, migrations when nodes start together, start-up
// errors, the job board's claim / lease / fence / sweep on two "nodes" (two stores on one
// database), limits counted across nodes, cancellation through NOTIFY, and a database lost
// while the daemon runs. Runs as pg.* against the test cluster (tests/server/CMakeLists.txt).

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <csignal>
#include <filesystem>
#include <thread>

#include "harness.h"
#include "job_board.h"
#include "pg_conn.h"
#include "pg_job_board.h"
#include "pg_schema.h"
#include "pg_store.h"
#include "polymorph/core/error.h"
#include "service_error.h"
#include "stream_hub.h"
#include "util.h"

namespace ps = polymorph::server;
namespace pg = polymorph::server::pg;
namespace pt = polymorph::test;
using nlohmann::json;

namespace {

struct IgnoreSigpipe {
  IgnoreSigpipe() { std::signal(SIGPIPE, SIG_IGN); }
} ignore_sigpipe;

const std::string kSpot = std::string(POLYMORPH_SHARED_DATA) + "/genus0/small/spot_dec300.obj";

/// A fresh database of its own for the running test.
std::string fresh_database() {
  const auto* t = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string key = std::string("server_pg_test/") + t->test_suite_name() + "." + t->name();
  pt::pg_drop_database_for(key);
  return pt::pg_database_for(key);
}

struct Exit {
  int code = -1;
  std::string output;  ///< stdout and stderr
};

/// Runs polymorphd to its end (at most `seconds`, then SIGKILL).
Exit run_polymorphd(const std::vector<std::string>& args, int seconds = 30) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
  std::vector<std::string> all = {POLYMORPHD};
  all.insert(all.end(), args.begin(), args.end());
  pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  close(fds[1]);
  Exit e;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
  for (;;) {
    pollfd p{fds[0], POLLIN, 0};
    if (std::chrono::steady_clock::now() > deadline) {
      kill(pid, SIGKILL);
      break;
    }
    if (poll(&p, 1, 100) <= 0) continue;
    char buf[4096];
    ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) break;
    e.output.append(buf, static_cast<size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  e.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return e;
}

ps::ServerConfig node_config(const std::string& db, const std::string& dir, const std::string& node, int lease_s = 2) {
  ps::ServerConfig c;
  c.database = db;
  c.data_dir = dir + "/" + node;
  c.node_id = node;
  c.lease_s = lease_s;
  c.log = false;
  return c;
}

/// A node's store and board ("node" a, b, ...).
struct Node {
  Node(const std::string& db, const std::string& dir, const std::string& name, int lease_s = 2, int max_attempts = 3)
      : cfg(node_config(db, dir, name, lease_s)) {
    cfg.max_attempts = max_attempts;
    store = std::make_unique<ps::PgStore>(cfg);
    board = store->job_board();
  }
  ~Node() {
    if (started) board->stop();
  }
  void start() {
    board->start(hub);
    started = true;
  }
  ps::ServerConfig cfg;
  ps::StreamHub hub;
  std::unique_ptr<ps::PgStore> store;
  ps::JobBoard* board = nullptr;
  bool started = false;
};

std::string add_mesh(ps::Store& s) {
  ps::MeshRecord m{ps::random_id(), "m", "obj", s.put_blob("mesh bytes"), 10, ps::now_rfc3339(), {{"vertices", 4}}};
  s.put_mesh(m);
  return m.id;
}

ps::JobRecord new_job(const std::string& mesh, const std::string& client = "10.0.0.1") {
  ps::JobRecord j;
  j.id = ps::random_id();
  j.mesh_a = j.mesh_b = mesh;
  j.features = {{"features", json::array()}};
  j.client = client;
  return j;
}

void exec(const std::string& db, const std::string& sql, const std::string& id) {
  pg::Connection c(db);
  c.exec(sql, pg::Params().add(id));
}

template <class Pred>
bool eventually(Pred pred, int ms = 5000) {
  const double until = ps::steady_ms() + ms;
  while (ps::steady_ms() < until) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

}  // namespace

TEST(PgUrl, PasswordsAreHiddenAndBadUrlsRefused) {
  EXPECT_EQ(pg::redact_url("postgresql://me:s3cret@db.example:5432/poly"), "postgresql://me:***@db.example:5432/poly");
  EXPECT_EQ(pg::redact_url("postgresql://me@db/poly?sslmode=require&password=s3cret&x=1"),
            "postgresql://me@db/poly?sslmode=require&password=***&x=1");
  EXPECT_EQ(pg::redact_url("postgres://db/poly"), "postgres://db/poly");
  EXPECT_NO_THROW(pg::check_url("postgresql:///poly?host=/tmp"));
  EXPECT_THROW(pg::check_url("mysql://db/poly"), pg::PgError);
  try {
    pg::check_url("postgresql://me:s3cret@db/poly?nosuchoption=1");
    ADD_FAILURE() << "an unknown option must be refused";
  } catch (const pg::PgError& e) {
    EXPECT_EQ(std::string(e.what()).find("s3cret"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("nosuchoption"), std::string::npos) << e.what();
  }
}

TEST(PgSchema, NodesStartingTogetherMigrateOnce) {
  const std::string db = fresh_database();
  std::vector<std::thread> nodes;
  std::vector<int> versions(6, -1);
  for (size_t i = 0; i < versions.size(); ++i)
    nodes.emplace_back([&, i] {
      pg::Connection c(db);
      versions[i] = pg::migrate(c, "node" + std::to_string(i));
    });
  for (auto& t : nodes) t.join();
  for (int v : versions) EXPECT_EQ(v, pg::known_schema_version());
  pg::Connection c(db);
  EXPECT_EQ(c.exec("SELECT count(*) FROM schema_version").i32(0, 0), pg::known_schema_version());
  EXPECT_EQ(pg::migrate(c, "later"), pg::known_schema_version());  // nothing left to do
  EXPECT_EQ(c.exec("SELECT count(*) FROM submit_guard").i32(0, 0), 1);
}

TEST(PgStartup, ANewerSchemaStopsTheStartWithAClearError) {
  const std::string db = fresh_database();
  {
    pg::Connection c(db);
    pg::migrate(c, "test");
    c.exec("INSERT INTO schema_version (version, name, applied_by) VALUES (99, '099_future.sql', 'a newer polymorphd')");
  }
  pt::TempDir dir;
  Exit e = run_polymorphd({"--port", "0", "--data-dir", dir.path(), "--database", db});
  EXPECT_EQ(e.code, 1) << e.output;
  EXPECT_NE(e.output.find("schema is version 99, newer than this polymorphd knows (" + std::to_string(pg::known_schema_version()) + ")"),
            std::string::npos)
      << e.output;
  EXPECT_EQ(e.output.find("listening"), std::string::npos) << e.output;
}

TEST(PgStartup, UnreachableOrMalformedDatabaseExitsNamingTheUrl) {
  pt::TempDir dir;
  // Nothing listens on port 1: the URL (password hidden) and libpq's reason, exit 1.
  Exit e = run_polymorphd({"--port", "0", "--data-dir", dir.path(), "--database", "postgresql://poly:s3cret@127.0.0.1:1/poly"});
  EXPECT_EQ(e.code, 1) << e.output;
  EXPECT_NE(e.output.find("postgresql://poly:***@127.0.0.1:1/poly"), std::string::npos) << e.output;
  EXPECT_NE(e.output.find("refused"), std::string::npos) << e.output;
  EXPECT_EQ(e.output.find("s3cret"), std::string::npos) << e.output;
  EXPECT_EQ(e.output.find("listening"), std::string::npos) << e.output;
  // A URL libpq cannot parse, another scheme, a role without a database, an unknown role: usage errors.
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"--database", "postgresql://poly:s3cret@db/poly?bogus=1"}, {"--database", "mysql://db/poly"},
        {"--role", "worker"}, {"--role", "janitor"}}) {
    std::vector<std::string> all = {"--port", "0", "--data-dir", dir.path()};
    all.insert(all.end(), args.begin(), args.end());
    Exit u = run_polymorphd(all);
    EXPECT_EQ(u.code, 2) << args.back() << ": " << u.output;
    EXPECT_EQ(u.output.find("s3cret"), std::string::npos) << u.output;
    EXPECT_EQ(u.output.find("listening"), std::string::npos) << u.output;
  }
  // The database through the environment when there is no --database.
  setenv("POLYMORPH_DATABASE_URL", "postgresql://poly:s3cret@127.0.0.1:1/poly", 1);
  Exit env = run_polymorphd({"--port", "0", "--data-dir", dir.path()});
  unsetenv("POLYMORPH_DATABASE_URL");
  EXPECT_EQ(env.code, 1) << env.output;
  EXPECT_NE(env.output.find("postgresql://poly:***@127.0.0.1:1/poly"), std::string::npos) << env.output;
}

// Blobs over several 1 MiB chunks: stored once, read by another node (its own cache), checked
// against their hash.
TEST(PgStore, BlobsOfSeveralChunksAcrossNodes) {
  const std::string db = fresh_database();
  pt::TempDir dir;
  Node a(db, dir.path(), "a"), b(db, dir.path(), "b");
  std::string bytes(5 * (1u << 19) + 123, '\0');  // 2.5 MiB and a bit
  uint32_t x = 12345;
  for (char& ch : bytes) ch = static_cast<char>((x = x * 1664525u + 1013904223u) >> 24);
  const std::string sha = a.store->put_blob(bytes);
  EXPECT_EQ(sha, ps::sha256_hex(bytes));
  EXPECT_EQ(b.store->put_blob(bytes), sha);  // already there: nothing written twice
  pg::Connection c(db);
  EXPECT_EQ(c.exec("SELECT count(*) FROM blob_chunks WHERE sha256 = $1", pg::Params().add(sha)).i32(0, 0), 3);
  EXPECT_EQ(c.exec("SELECT chunks, bytes FROM blobs WHERE sha256 = $1", pg::Params().add(sha)).i64(0, 1), static_cast<int64_t>(bytes.size()));
  Node fresh(db, dir.path(), "c");
  EXPECT_EQ(fresh.store->get_blob(sha).value_or(""), bytes);
  EXPECT_TRUE(std::filesystem::exists(dir.path() + "/c/blob-cache/" + sha.substr(0, 2) + "/" + sha.substr(2))) << "cached by hash";
  EXPECT_EQ(fresh.store->get_blob(sha).value_or(""), bytes);  // from the cache
  EXPECT_EQ(a.store->put_blob(""), ps::sha256_hex(""));
  EXPECT_EQ(Node(db, dir.path(), "d").store->get_blob(ps::sha256_hex("")).value_or("x"), "");
  EXPECT_FALSE(b.store->get_blob(std::string(64, 'a')).has_value());
  EXPECT_FALSE(b.store->get_blob("../../etc/passwd").has_value());
  // Bytes changed in the database behind the nodes' back are refused, not served.
  c.exec("UPDATE blob_chunks SET data = set_byte(data, 10, (get_byte(data, 10) + 1) % 256) WHERE sha256 = $1 AND idx = 1",
         pg::Params().add(sha));
  try {
    Node(db, dir.path(), "e").store->get_blob(sha);
    ADD_FAILURE() << "a blob that does not match its hash must not be served";
  } catch (const polymorph::Error& e) {
    EXPECT_EQ(e.code(), polymorph::ErrorCode::kIoError);
    EXPECT_NE(std::string(e.what()).find("does not match its hash"), std::string::npos) << e.what();
  }
}

// A stalls past its lease: B's sweeper gives the job back to the queue (with backoff), B claims
// it as attempt 2, and from then on every write of A's attempt is refused; A's lease keeper sees
// it at its next renewal and stops A's run. B's completion is the only result.
TEST(PgBoard, ClaimRenewFenceAndSweep) {
  const std::string db = fresh_database();
  pt::TempDir dir;
  Node a(db, dir.path(), "a"), b(db, dir.path(), "b");
  const std::string mesh = add_mesh(*a.store);
  ps::JobRecord job = a.board->submit(new_job(mesh), 64, 4);
  EXPECT_EQ(job.state, ps::JobState::kQueued);
  EXPECT_EQ(b.board->queued(), 1u);

  auto first = a.board->claim();
  ASSERT_TRUE(first);
  EXPECT_EQ(first->id, job.id);
  EXPECT_EQ(first->attempts, 1);
  EXPECT_EQ(first->state, ps::JobState::kRunning);
  EXPECT_EQ(first->node, "a");
  EXPECT_FALSE(b.board->claim()) << "a claimed job is not claimed twice";
  first->stage = "overlay";
  EXPECT_TRUE(a.board->save_progress(*first));
  const std::string frame_sha = a.store->put_blob("frame of attempt 1");
  EXPECT_TRUE(a.board->add_preview(*first, {0, frame_sha, {0}}));
  EXPECT_EQ(b.store->patch_frames(job.id, 0).size(), 1u);

  // A stalls: its lease runs out.
  exec(db, "UPDATE jobs SET lease_until = now() - interval '1 second' WHERE id = $1", job.id);
  EXPECT_EQ(static_cast<ps::PgJobBoard*>(b.board)->sweep(), 1);
  auto requeued = b.store->get_job(job.id);
  ASSERT_TRUE(requeued);
  EXPECT_EQ(requeued->state, ps::JobState::kQueued);
  EXPECT_EQ(requeued->attempts, 1);
  EXPECT_FALSE(b.board->claim()) << "the backoff holds the job back";
  exec(db, "UPDATE jobs SET run_after = now() WHERE id = $1", job.id);
  auto second = b.board->claim();
  ASSERT_TRUE(second);
  EXPECT_EQ(second->attempts, 2);
  EXPECT_EQ(second->node, "b");
  EXPECT_TRUE(b.store->patch_frames(job.id, 0).empty()) << "attempt 1's previews are not attempt 2's";

  // Every write of attempt 1 is refused now.
  EXPECT_FALSE(a.board->save_progress(*first));
  EXPECT_FALSE(a.board->add_preview(*first, {1, frame_sha, {1}}));
  ps::JobRecord late = *first;
  late.state = ps::JobState::kDone;
  late.revision = 1;
  const ps::RevisionRecord rev1{job.id, 1, frame_sha, frame_sha, nullptr, ps::now_rfc3339()};
  EXPECT_FALSE(a.board->complete(late, rev1, {{0, frame_sha, {0}}}));
  late.state = ps::JobState::kFailed;
  EXPECT_FALSE(a.board->finish(late));

  // A's keeper finds out at its next renewal and stops A's run; B's lease is kept alive.
  a.start();
  b.start();
  auto a_cancel = std::make_shared<std::atomic<bool>>(false), b_cancel = std::make_shared<std::atomic<bool>>(false);
  auto a_lease = a.board->hold(*first, a_cancel);
  auto b_lease = b.board->hold(*second, b_cancel);
  EXPECT_TRUE(eventually([&] { return a_lease->lost() && a_cancel->load(); }));
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));  // longer than the 2 s lease
  EXPECT_FALSE(b_lease->lost());
  EXPECT_FALSE(b_cancel->load());
  EXPECT_EQ(static_cast<ps::PgJobBoard*>(a.board)->sweep(), 0) << "a renewed lease is not swept";

  ps::JobRecord done = *second;
  done.state = ps::JobState::kDone;
  done.revision = 1;
  done.progress = 1;
  EXPECT_TRUE(b.board->complete(done, rev1, {{0, frame_sha, {0}}}));
  EXPECT_FALSE(b.board->complete(done, rev1, {{0, frame_sha, {0}}})) << "one completion per attempt";
  auto stored = a.store->get_job(job.id);
  ASSERT_TRUE(stored);
  EXPECT_EQ(stored->state, ps::JobState::kDone);
  EXPECT_EQ(stored->attempts, 2);
  pg::Connection c(db);
  EXPECT_EQ(c.exec("SELECT count(*) FROM revisions WHERE job_id = $1", pg::Params().add(job.id)).i32(0, 0), 1);
  EXPECT_EQ(a.store->patch_frames(job.id, 1).size(), 1u);
  EXPECT_TRUE(a.store->patch_frames(job.id, 0).empty());
}

TEST(PgBoard, MaxAttemptsFailTheJobWithAClearError) {
  const std::string db = fresh_database();
  pt::TempDir dir;
  Node a(db, dir.path(), "a", 2, /*max_attempts=*/2);
  ps::JobRecord job = a.board->submit(new_job(add_mesh(*a.store)), 64, 4);
  auto* board = static_cast<ps::PgJobBoard*>(a.board);
  for (int attempt = 1; attempt <= 2; ++attempt) {
    exec(db, "UPDATE jobs SET run_after = now() WHERE id = $1", job.id);
    auto c = a.board->claim();
    ASSERT_TRUE(c);
    EXPECT_EQ(c->attempts, attempt);
    exec(db, "UPDATE jobs SET lease_until = now() - interval '1 second' WHERE id = $1", job.id);
    EXPECT_EQ(board->sweep(), 1);
  }
  auto failed = a.store->get_job(job.id);
  ASSERT_TRUE(failed);
  EXPECT_EQ(failed->state, ps::JobState::kFailed);
  ASSERT_TRUE(failed->error.is_object());
  const std::string message = failed->error.value("message", "");
  EXPECT_NE(message.find("interrupted 2 times"), std::string::npos) << message;
  EXPECT_NE(message.find("--max-attempts 2"), std::string::npos) << message;
  EXPECT_EQ(failed->error["details"]["attempts"], 2);
  EXPECT_EQ(failed->error["details"]["node"], "a");
  EXPECT_FALSE(a.board->claim());
}

// Two nodes share the per-client limit and the queue bound; submits racing on both never get
// past them.
TEST(PgBoard, LimitsAreCountedAcrossNodes) {
  const std::string db = fresh_database();
  pt::TempDir dir;
  Node a(db, dir.path(), "a"), b(db, dir.path(), "b");
  const std::string mesh = add_mesh(*a.store);
  a.board->submit(new_job(mesh, "c1"), 3, 2);
  b.board->submit(new_job(mesh, "c1"), 3, 2);
  try {
    a.board->submit(new_job(mesh, "c1"), 3, 2);
    ADD_FAILURE() << "a third job of c1 must be refused";
  } catch (const polymorph::Error& e) {
    EXPECT_EQ(e.code(), polymorph::ErrorCode::kLimitExceeded);
    EXPECT_EQ(e.details().value("limit", ""), "jobs_per_client");
  }
  b.board->submit(new_job(mesh, "c2"), 3, 2);
  try {
    a.board->submit(new_job(mesh, "c3"), 3, 2);
    ADD_FAILURE() << "a fourth queued job must be refused";
  } catch (const ps::ServiceError& e) {
    EXPECT_EQ(e.code(), ps::ServiceCode::kOverloaded);
  }
  // Racing: 12 submits of one client on two nodes, limit 4 (queue bound high).
  std::atomic<int> accepted{0}, refused{0};
  std::vector<std::thread> threads;
  for (int i = 0; i < 12; ++i)
    threads.emplace_back([&, i] {
      try {
        (i % 2 ? a : b).board->submit(new_job(mesh, "racer"), 1000, 4);
        ++accepted;
      } catch (const polymorph::Error&) {
        ++refused;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(accepted.load(), 4);
  EXPECT_EQ(refused.load(), 8);
}

// A cancel on node B reaches the run on node A at once (NOTIFY), long before A's next renewal.
TEST(PgBoard, CancelReachesTheRunningNodeThroughNotify) {
  const std::string db = fresh_database();
  pt::TempDir dir;
  Node a(db, dir.path(), "a", /*lease_s=*/60), b(db, dir.path(), "b", 60);
  a.start();
  b.start();
  const std::string mesh = add_mesh(*a.store);
  ps::JobRecord queued = b.board->submit(new_job(mesh), 64, 4);
  ps::JobRecord running = a.board->submit(new_job(mesh), 64, 4);
  auto claimed = a.board->claim();
  ASSERT_TRUE(claimed);
  ASSERT_EQ(claimed->id, queued.id);  // oldest first
  auto flag = std::make_shared<std::atomic<bool>>(false);
  auto lease = a.board->hold(*claimed, flag);
  ASSERT_TRUE(eventually([&] { return static_cast<ps::PgJobBoard*>(a.board)->database_up(); }));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a's LISTEN is in place

  auto [how, rec] = b.board->cancel(claimed->id, {{"code", "canceled"}, {"message", "x"}, {"details", json::object()}});
  EXPECT_EQ(how, ps::JobBoard::CancelOutcome::kRequested);
  EXPECT_EQ(rec.state, ps::JobState::kRunning);
  EXPECT_TRUE(eventually([&] { return flag->load(); }, 3000)) << "the cancel did not reach node a (renewals are 20 s apart)";
  EXPECT_FALSE(lease->lost());
  ps::JobRecord canceled = *claimed;
  canceled.state = ps::JobState::kCanceled;
  EXPECT_TRUE(a.board->finish(canceled));

  auto [how2, rec2] = a.board->cancel(running.id, {{"code", "canceled"}, {"message", "before it started"}, {"details", json::object()}});
  EXPECT_EQ(how2, ps::JobBoard::CancelOutcome::kCanceled);
  EXPECT_EQ(rec2.state, ps::JobState::kCanceled);
  EXPECT_EQ(b.board->cancel(running.id, nullptr).first, ps::JobBoard::CancelOutcome::kEnded);
  EXPECT_EQ(b.board->cancel(ps::random_id(), nullptr).first, ps::JobBoard::CancelOutcome::kNotFound);
  EXPECT_FALSE(a.board->claim());
}

// The database goes away under a running daemon: the API answers 503 unavailable with
// Retry-After, /healthz and /metrics keep answering (polymorphd_database_up 0); when the
// database is back the daemon carries on by itself and runs a job again.
TEST(PgFault, DatabaseLostWhileRunningAnswers503AndRecovers) {
  pt::TempDir dir;
  const std::string state = dir.path() + "/cluster";
  const std::string script = POLYMORPH_PG_CLUSTER;
  ASSERT_EQ(std::system((script + " start " + state + " >/dev/null").c_str()), 0);
  struct Stop {
    std::string cmd;
    ~Stop() { [[maybe_unused]] int r = std::system(cmd.c_str()); }
  } stop{script + " stop " + state};
  std::ifstream url_file(state + "/url");
  std::string url;
  std::getline(url_file, url);
  ASSERT_FALSE(url.empty());

  pt::Daemon d(dir.path() + "/data", {"--database", url, "--lease-seconds", "2", "--test-frame-delay-ms", "100",
                                      "--stream-batch-points", "0", "--quiet"});
  const int port = d.port();
  auto up = [&](const std::string& file, const std::string& name) {
    auto a = pt::http_call(port, pt::http::verb::post, "/api/v1/meshes?name=" + name,
                           pt::read_bytes(std::string(POLYMORPH_SHARED_DATA) + "/genus0/small/" + file), "model/obj");
    EXPECT_EQ(a.status, 201u) << a.body;
    return a.json().value("id", "");
  };
  const std::string spot = up("spot_dec300.obj", "spot"), blub = up("blub_dec300.obj", "blub");
  const json features = json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"));
  const json body = {{"mesh_a", spot}, {"mesh_b", blub}, {"features", features}};
  auto submit = [&] {
    auto job = pt::post_json(port, "/api/v1/jobs", body);
    EXPECT_EQ(job.status, 202u) << job.body;
    return job.json().value("id", "");
  };
  auto state_of = [&](const std::string& id) { return pt::get(port, "/api/v1/jobs/" + id).json(); };
  // A job runs when the database goes, for longer than the 2 s lease.
  const std::string during = submit();
  ASSERT_TRUE(eventually([&] { return state_of(during).value("state", "") == "running"; }, 30000));

  ASSERT_EQ(std::system((script + " pause " + state).c_str()), 0);
  const double lost_at = ps::steady_ms();
  auto down = pt::get(port, "/api/v1/jobs");
  EXPECT_EQ(down.status, 503u) << down.body;
  EXPECT_EQ(down.json()["error"]["code"], "unavailable") << down.body;
  ASSERT_FALSE(down.header("retry-after").empty());
  EXPECT_GE(std::stoi(down.header("retry-after")), 1);
  EXPECT_EQ(pt::get(port, "/api/v1/meshes/" + spot).status, 503u);
  EXPECT_EQ(pt::post_json(port, "/api/v1/jobs", body).status, 503u);
  EXPECT_EQ(pt::get(port, "/healthz").status, 200u);
  auto metrics = pt::get(port, "/metrics");
  EXPECT_EQ(metrics.status, 200u);
  EXPECT_NE(metrics.body.find("polymorphd_database_up 0"), std::string::npos) << metrics.body;
  std::this_thread::sleep_for(std::chrono::milliseconds(std::max(0, 3000 - static_cast<int>(ps::steady_ms() - lost_at))));

  ASSERT_EQ(std::system((script + " resume " + state).c_str()), 0);
  EXPECT_TRUE(eventually([&] { return pt::get(port, "/api/v1/meshes/" + spot).status == 200u; }, 15000));
  // The interrupted job is not lost: it ends done (run again once its lease ran out, or its run
  // carried on), and a new job runs.
  const std::string after = submit();
  json j;
  for (const std::string& id : {during, after}) {
    EXPECT_TRUE(eventually([&] {
      j = state_of(id);
      return j.value("state", "") == "done";
    }, 60000)) << j.dump();
    EXPECT_LE(j.value("attempts", 0), 3);
  }
  EXPECT_NE(pt::get(port, "/metrics").body.find("polymorphd_database_up 1"), std::string::npos);
  EXPECT_NE(d.log_text().find("retrying with backoff"), std::string::npos) << d.log_text();
}

// Roles and any-node access: node 1 and node 3 serve the API only, node 2 only runs jobs (and
// refuses the API). A job submitted on node 3 runs on node 2 and is read, streamed, followed and
// downloaded through node 1; a trajectory update through node 3 reaches node 1's follower; a
// cancel through node 3 stops a run on node 2.
TEST(PgNodes, EveryEndpointBehavesTheSameOnAnyNode) {
  pt::TempDir dir;
  const std::string db = fresh_database();
  auto node = [&](const std::string& name, const std::string& role) {
    return std::make_unique<pt::Daemon>(dir.path() + "/" + name,
                                        std::vector<std::string>{"--database", db, "--node-id", name, "--role", role, "--lease-seconds",
                                                                 "2", "--test-frame-delay-ms", "60", "--stream-batch-points", "0",
                                                                 "--quiet"});
  };
  auto n1 = node("api1", "api"), n2 = node("worker2", "worker"), n3 = node("api3", "api");
  const int p1 = n1->port(), p2 = n2->port(), p3 = n3->port();

  auto refused = pt::get(p2, "/api/v1/jobs");
  EXPECT_EQ(refused.status, 404u);
  EXPECT_NE(refused.body.find("--role worker"), std::string::npos) << refused.body;
  EXPECT_EQ(pt::get(p2, "/healthz").status, 200u);
  EXPECT_NE(pt::get(p2, "/metrics").body.find("role=\"worker\""), std::string::npos);

  auto up = [&](int port, const std::string& file, const std::string& name) {
    auto a = pt::http_call(port, pt::http::verb::post, "/api/v1/meshes?name=" + name,
                           pt::read_bytes(std::string(POLYMORPH_SHARED_DATA) + "/genus0/small/" + file), "model/obj");
    EXPECT_EQ(a.status, 201u) << a.body;
    return a.json().value("id", "");
  };
  const std::string spot = up(p1, "spot_dec300.obj", "spot"), blub = up(p3, "blub_dec300.obj", "blub");
  const json features = json::parse(pt::read_bytes(std::string(POLYMORPH_SOURCE_DIR) + "/examples/spot_blub_octahedron.json"));
  const json body = {{"mesh_a", spot}, {"mesh_b", blub}, {"features", features}};
  auto sub = pt::post_json(p3, "/api/v1/jobs", body);
  ASSERT_EQ(sub.status, 202u) << sub.body;
  const std::string id = sub.json()["id"];

  // Streamed through node 1 from the start (queued) to done; the follower stays open.
  pt::WsClient ws(p1, "/api/v1/jobs/" + id + "/stream?follow=true");
  ws.set_timeout(60);
  std::vector<json> events;
  std::map<int, std::string> frames;  // newest message per first patch
  pt::WsMessage m;
  json pending;
  auto read_until = [&](const std::string& type) {
    while (ws.read(m)) {
      if (m.text) {
        events.push_back(json::parse(m.data));
        if (events.back()["type"] == "patch") pending = events.back();
        if (events.back()["type"] == type) return true;
      } else if (!pending.is_null()) {
        frames[pending["patch"].get<int>()] = m.data;
        pending = nullptr;
      }
    }
    return false;
  };
  ASSERT_TRUE(read_until("done"));
  auto job = pt::get(p1, "/api/v1/jobs/" + id).json();
  EXPECT_EQ(job["state"], "done");
  EXPECT_EQ(job["node"], "worker2");
  EXPECT_EQ(job["attempts"], 1);
  auto drc1 = pt::get(p3, "/api/v1/jobs/" + id + "/result.drc");
  ASSERT_EQ(drc1.status, 200u);
  for (const auto& f : pt::parse_frames(drc1.body)) {
    ASSERT_TRUE(frames.count(f.patch)) << "patch " << f.patch;
    EXPECT_EQ(pt::parse_frames(frames[f.patch]).front().payload, f.payload);
  }
  EXPECT_EQ(pt::get(p1, "/api/v1/jobs/" + id + "/result.glb").body, pt::get(p3, "/api/v1/jobs/" + id + "/result.glb").body);

  // A trajectory update through node 3 reaches the follower on node 1 with revision 2's frames.
  const json traj = {{"trajectories", {{{"feature", 4}, {"tangent_a", {0.0, 2.0, 0.0}}, {"tangent_b", {0.0, -2.0, 0.0}}}}},
                     {"options", {{"easing", "smoothstep"}}}};
  auto put = pt::http_call(p3, pt::http::verb::put, "/api/v1/jobs/" + id + "/trajectories", traj.dump(), "application/json");
  ASSERT_EQ(put.status, 200u) << put.body;
  EXPECT_EQ(put.json()["revision"], 2);
  frames.clear();
  ASSERT_TRUE(read_until("revision"));
  EXPECT_EQ(events.back()["revision"], 2);
  auto drc2 = pt::get(p1, "/api/v1/jobs/" + id + "/result.drc?revision=2");
  ASSERT_EQ(drc2.status, 200u);
  std::string joined;
  for (const auto& [patch, bytes] : frames) joined += bytes;
  EXPECT_EQ(joined, drc2.body) << "revision 2 on node 1's follow stream is result.drc?revision=2";
  ws.close();

  // A cancel through node 3 stops the run on node 2.
  auto sub2 = pt::post_json(p1, "/api/v1/jobs", body);
  ASSERT_EQ(sub2.status, 202u) << sub2.body;
  const std::string id2 = sub2.json()["id"];
  ASSERT_TRUE(eventually([&] { return pt::get(p3, "/api/v1/jobs/" + id2).json().value("state", "") == "running"; }, 30000));
  auto del = pt::http_call(p3, pt::http::verb::delete_, "/api/v1/jobs/" + id2);
  EXPECT_EQ(del.status, 202u) << del.body;
  json j2;
  EXPECT_TRUE(eventually([&] {
    j2 = pt::get(p1, "/api/v1/jobs/" + id2).json();
    return j2.value("state", "") == "canceled";
  }, 10000)) << j2.dump();
  EXPECT_EQ(pt::http_call(p1, pt::http::verb::delete_, "/api/v1/jobs/" + id2).status, 409u);
  auto list = pt::get(p3, "/api/v1/jobs").json();
  EXPECT_EQ(list["jobs"].size(), 2u);
}
