// The embedded Store: SQLite for records, a content-addressed folder for blobs.

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>

#include "blob_folder.h"
#include "polymorph/core/error.h"
#include "store.h"
#include "util.h"

namespace polymorph::server {

namespace fs = std::filesystem;

std::string_view job_state_name(JobState s) {
  switch (s) {
    case JobState::kQueued: return "queued";
    case JobState::kRunning: return "running";
    case JobState::kDone: return "done";
    case JobState::kFailed: return "failed";
    case JobState::kCanceled: return "canceled";
  }
  return "failed";
}

JobState job_state_from_name(std::string_view s) {
  if (s == "queued") return JobState::kQueued;
  if (s == "running") return JobState::kRunning;
  if (s == "done") return JobState::kDone;
  if (s == "failed") return JobState::kFailed;
  if (s == "canceled") return JobState::kCanceled;
  throw Error(ErrorCode::kInternal, "store: unknown job state '" + std::string(s) + "'");
}

namespace {

/// A prepared statement that finalizes itself.
class Stmt {
 public:
  Stmt(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &s_, nullptr) != SQLITE_OK)
      throw Error(ErrorCode::kIoError, std::string("store: cannot prepare statement: ") + sqlite3_errmsg(db));
  }
  ~Stmt() { sqlite3_finalize(s_); }
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;

  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, int64_t v) {
    sqlite3_bind_int64(s_, i, v);
    return *this;
  }
  Stmt& bind(int i, int v) { return bind(i, static_cast<int64_t>(v)); }
  Stmt& bind(int i, double v) {
    sqlite3_bind_double(s_, i, v);
    return *this;
  }
  /// true while there is a row.
  bool step() {
    int rc = sqlite3_step(s_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw Error(ErrorCode::kIoError, std::string("store: ") + sqlite3_errmsg(db_));
  }
  std::string text(int col) {
    const unsigned char* t = sqlite3_column_text(s_, col);
    return t ? std::string(reinterpret_cast<const char*>(t), static_cast<size_t>(sqlite3_column_bytes(s_, col))) : std::string();
  }
  int64_t i64(int col) { return sqlite3_column_int64(s_, col); }
  double f64(int col) { return sqlite3_column_double(s_, col); }

 private:
  sqlite3* db_;
  sqlite3_stmt* s_ = nullptr;
};

nlohmann::json parse_json_column(const std::string& s) {
  if (s.empty()) return nullptr;
  return nlohmann::json::parse(s, nullptr, false);
}

class SqliteStore final : public Store {
 public:
  explicit SqliteStore(const std::string& dir) : blobs_(fs::path(dir) / "blobs") {
    fs::path db_path = fs::path(dir) / "polymorph.db";
    if (sqlite3_open_v2(db_path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                        nullptr) != SQLITE_OK) {
      std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
      sqlite3_close(db_);
      throw Error(ErrorCode::kIoError, "cannot open " + db_path.string() + ": " + msg);
    }
    sqlite3_busy_timeout(db_, 5000);
    exec("PRAGMA journal_mode=WAL");
    exec("PRAGMA synchronous=FULL");
    exec("PRAGMA foreign_keys=ON");
    exec(R"(CREATE TABLE IF NOT EXISTS meshes(
      id TEXT PRIMARY KEY, name TEXT NOT NULL, format TEXT NOT NULL, sha256 TEXT NOT NULL,
      bytes INTEGER NOT NULL, created_at TEXT NOT NULL, info TEXT NOT NULL, seq INTEGER NOT NULL))");
    exec(R"(CREATE TABLE IF NOT EXISTS jobs(
      id TEXT PRIMARY KEY, mesh_a TEXT NOT NULL REFERENCES meshes(id), mesh_b TEXT NOT NULL REFERENCES meshes(id),
      features TEXT NOT NULL, client TEXT NOT NULL, state TEXT NOT NULL, stage TEXT NOT NULL,
      progress REAL NOT NULL, attempts INTEGER NOT NULL, revision INTEGER NOT NULL,
      patches_total INTEGER NOT NULL, patches_done INTEGER NOT NULL, stats TEXT NOT NULL, error TEXT NOT NULL,
      created_at TEXT NOT NULL, updated_at TEXT NOT NULL, seq INTEGER NOT NULL))");
    exec("CREATE INDEX IF NOT EXISTS jobs_state ON jobs(state, seq)");
    exec(R"(CREATE TABLE IF NOT EXISTS revisions(
      job_id TEXT NOT NULL REFERENCES jobs(id), revision INTEGER NOT NULL, glb_sha256 TEXT NOT NULL,
      drc_sha256 TEXT NOT NULL, trajectories TEXT NOT NULL, created_at TEXT NOT NULL,
      PRIMARY KEY(job_id, revision)))");
    exec(R"(CREATE TABLE IF NOT EXISTS patch_frames(
      job_id TEXT NOT NULL REFERENCES jobs(id), revision INTEGER NOT NULL, patch INTEGER NOT NULL,
      sha256 TEXT NOT NULL, patches TEXT NOT NULL DEFAULT '', PRIMARY KEY(job_id, revision, patch)))");
    {
      // Data dirs from before batched frames: add the column (empty = the frame holds `patch` only).
      bool has_patches = false;
      Stmt cols(db_, "PRAGMA table_info(patch_frames)");
      while (cols.step()) has_patches = has_patches || cols.text(1) == "patches";
      if (!has_patches) exec("ALTER TABLE patch_frames ADD COLUMN patches TEXT NOT NULL DEFAULT ''");
    }
    Stmt s(db_, "SELECT COALESCE(MAX(seq), 0) FROM (SELECT seq FROM meshes UNION ALL SELECT seq FROM jobs)");
    if (s.step()) seq_ = s.i64(0);
  }
  ~SqliteStore() override { sqlite3_close(db_); }

  std::string put_blob(std::string_view bytes) override { return blobs_.put(bytes); }
  std::optional<std::string> get_blob(const std::string& sha) override { return blobs_.get(sha); }

  void put_mesh(const MeshRecord& m) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, "INSERT OR REPLACE INTO meshes(id,name,format,sha256,bytes,created_at,info,seq) VALUES(?,?,?,?,?,?,?,?)");
    s.bind(1, m.id).bind(2, m.name).bind(3, m.format).bind(4, m.sha256).bind(5, m.bytes).bind(6, m.created_at)
        .bind(7, m.info.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)).bind(8, ++seq_);
    s.step();
  }

  std::optional<MeshRecord> get_mesh(const std::string& id) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, "SELECT id,name,format,sha256,bytes,created_at,info FROM meshes WHERE id=?");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return mesh_row(s);
  }

  std::vector<MeshRecord> list_meshes() override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, "SELECT id,name,format,sha256,bytes,created_at,info FROM meshes ORDER BY seq DESC");
    std::vector<MeshRecord> out;
    while (s.step()) out.push_back(mesh_row(s));
    return out;
  }

  void put_job(const JobRecord& j) override {
    std::lock_guard<std::mutex> lock(mu_);
    // Keep the original insertion order (seq) when replacing.
    int64_t seq = 0;
    {
      Stmt q(db_, "SELECT seq FROM jobs WHERE id=?");
      q.bind(1, j.id);
      seq = q.step() ? q.i64(0) : ++seq_;
    }
    Stmt s(db_, R"(INSERT OR REPLACE INTO jobs(id,mesh_a,mesh_b,features,client,state,stage,progress,attempts,
      revision,patches_total,patches_done,stats,error,created_at,updated_at,seq) VALUES(?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?))");
    s.bind(1, j.id).bind(2, j.mesh_a).bind(3, j.mesh_b).bind(4, j.features.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)).bind(5, j.client)
        .bind(6, std::string(job_state_name(j.state))).bind(7, j.stage).bind(8, j.progress).bind(9, j.attempts)
        .bind(10, j.revision).bind(11, j.patches_total).bind(12, j.patches_done).bind(13, j.stats.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace))
        .bind(14, j.error.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)).bind(15, j.created_at).bind(16, j.updated_at).bind(17, seq);
    s.step();
  }

  std::optional<JobRecord> get_job(const std::string& id) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, (std::string(kJobCols) + " WHERE id=?").c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return job_row(s);
  }

  std::vector<JobRecord> list_jobs() override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, (std::string(kJobCols) + " ORDER BY seq DESC").c_str());
    std::vector<JobRecord> out;
    while (s.step()) out.push_back(job_row(s));
    return out;
  }

  std::vector<JobRecord> jobs_in_state(JobState st) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, (std::string(kJobCols) + " WHERE state=? ORDER BY seq ASC").c_str());
    s.bind(1, std::string(job_state_name(st)));
    std::vector<JobRecord> out;
    while (s.step()) out.push_back(job_row(s));
    return out;
  }

  void put_revision(const RevisionRecord& r) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, "INSERT OR REPLACE INTO revisions(job_id,revision,glb_sha256,drc_sha256,trajectories,created_at) VALUES(?,?,?,?,?,?)");
    s.bind(1, r.job_id).bind(2, r.revision).bind(3, r.glb_sha256).bind(4, r.drc_sha256)
        .bind(5, r.trajectories.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)).bind(6, r.created_at);
    s.step();
  }

  std::optional<RevisionRecord> get_revision(const std::string& job_id, int revision) override {
    std::lock_guard<std::mutex> lock(mu_);
    const char* sql = revision > 0
        ? "SELECT job_id,revision,glb_sha256,drc_sha256,trajectories,created_at FROM revisions WHERE job_id=? AND revision=?"
        : "SELECT job_id,revision,glb_sha256,drc_sha256,trajectories,created_at FROM revisions WHERE job_id=? ORDER BY revision DESC LIMIT 1";
    Stmt s(db_, sql);
    s.bind(1, job_id);
    if (revision > 0) s.bind(2, revision);
    if (!s.step()) return std::nullopt;
    RevisionRecord r;
    r.job_id = s.text(0);
    r.revision = static_cast<int>(s.i64(1));
    r.glb_sha256 = s.text(2);
    r.drc_sha256 = s.text(3);
    r.trajectories = parse_json_column(s.text(4));
    r.created_at = s.text(5);
    return r;
  }

  void put_patch_frame(const std::string& job_id, int revision, const PatchFrameRecord& p) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, "INSERT OR REPLACE INTO patch_frames(job_id,revision,patch,sha256,patches) VALUES(?,?,?,?,?)");
    const bool single = p.patches.empty() || (p.patches.size() == 1 && p.patches[0] == p.patch);
    s.bind(1, job_id).bind(2, revision).bind(3, p.patch).bind(4, p.sha256).bind(5, single ? std::string() : nlohmann::json(p.patches).dump());
    s.step();
  }

  std::vector<PatchFrameRecord> patch_frames(const std::string& job_id, int revision) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, "SELECT patch,sha256,patches FROM patch_frames WHERE job_id=? AND revision=? ORDER BY patch");
    s.bind(1, job_id).bind(2, revision);
    std::vector<PatchFrameRecord> out;
    while (s.step()) {
      PatchFrameRecord r{static_cast<int>(s.i64(0)), s.text(1), {}};
      const nlohmann::json list = parse_json_column(s.text(2));
      if (list.is_array())
        for (const auto& p : list)
          if (p.is_number_integer()) r.patches.push_back(p.get<int>());
      if (r.patches.empty()) r.patches = {r.patch};
      out.push_back(std::move(r));
    }
    return out;
  }

  void delete_patch_frames(const std::string& job_id, int revision) override {
    std::lock_guard<std::mutex> lock(mu_);
    Stmt s(db_, "DELETE FROM patch_frames WHERE job_id=? AND revision=?");
    s.bind(1, job_id).bind(2, revision);
    s.step();
  }

 private:
  static constexpr const char* kJobCols =
      "SELECT id,mesh_a,mesh_b,features,client,state,stage,progress,attempts,revision,patches_total,"
      "patches_done,stats,error,created_at,updated_at FROM jobs";

  void exec(const char* sql) {
    char* err = nullptr;
    if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
      std::string msg = err ? err : "unknown";
      sqlite3_free(err);
      throw Error(ErrorCode::kIoError, "store: " + msg);
    }
  }

  static MeshRecord mesh_row(Stmt& s) {
    MeshRecord m;
    m.id = s.text(0);
    m.name = s.text(1);
    m.format = s.text(2);
    m.sha256 = s.text(3);
    m.bytes = s.i64(4);
    m.created_at = s.text(5);
    m.info = parse_json_column(s.text(6));
    return m;
  }

  static JobRecord job_row(Stmt& s) {
    JobRecord j;
    j.id = s.text(0);
    j.mesh_a = s.text(1);
    j.mesh_b = s.text(2);
    j.features = parse_json_column(s.text(3));
    j.client = s.text(4);
    j.state = job_state_from_name(s.text(5));
    j.stage = s.text(6);
    j.progress = s.f64(7);
    j.attempts = static_cast<int>(s.i64(8));
    j.revision = static_cast<int>(s.i64(9));
    j.patches_total = static_cast<int>(s.i64(10));
    j.patches_done = static_cast<int>(s.i64(11));
    j.stats = parse_json_column(s.text(12));
    j.error = parse_json_column(s.text(13));
    j.created_at = s.text(14);
    j.updated_at = s.text(15);
    return j;
  }

  BlobFolder blobs_;
  sqlite3* db_ = nullptr;
  std::mutex mu_;
  int64_t seq_ = 0;
};

}  // namespace

std::unique_ptr<Store> open_sqlite_store(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kIoError, "cannot create data folder " + dir + ": " + ec.message());
  return std::make_unique<SqliteStore>(dir);
}

}  // namespace polymorph::server
