#include "pg_store.h"

#include <algorithm>
#include <filesystem>

#include "pg_job_board.h"
#include "pg_schema.h"
#include "polymorph/core/error.h"
#include "service_error.h"
#include "util.h"

namespace polymorph::server {

namespace {

constexpr size_t kChunkBytes = 1u << 20;  // one bytea row per MiB of a blob

std::string dump(const nlohmann::json& j) { return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace); }

nlohmann::json parse_json_column(const std::string& s) {
  if (s.empty()) return nullptr;
  return nlohmann::json::parse(s, nullptr, false);
}

std::string from_hex(std::string_view hex) {
  auto nib = [](char c) { return c <= '9' ? c - '0' : (c | 0x20) - 'a' + 10; };
  std::string out;
  out.reserve(hex.size() / 2);
  for (size_t i = 0; i + 1 < hex.size(); i += 2) out.push_back(static_cast<char>(nib(hex[i]) << 4 | nib(hex[i + 1])));
  return out;
}

std::vector<int> patches_of(const std::string& text, int first) {
  std::vector<int> out;
  const nlohmann::json list = parse_json_column(text);
  if (list.is_array())
    for (const auto& p : list)
      if (p.is_number_integer()) out.push_back(p.get<int>());
  if (out.empty()) out = {first};
  return out;
}

const char* kMeshCols = "id, encode(name, 'hex'), format, sha256, bytes, created_at, info";

MeshRecord mesh_row(const pg::Result& r, int i) {
  MeshRecord m;
  m.id = r.str(i, 0);
  m.name = from_hex(r.str(i, 1));
  m.format = r.str(i, 2);
  m.sha256 = r.str(i, 3);
  m.bytes = r.i64(i, 4);
  m.created_at = r.str(i, 5);
  m.info = parse_json_column(r.str(i, 6));
  return m;
}

size_t pool_size(const ServerConfig& cfg) {
  return static_cast<size_t>(cfg.io_threads + cfg.workers + cfg.job_workers) + 3;
}

/// A node stopped (SIGSTOP, a frozen VM) inside a transaction would keep its row locks, and the
/// sweeper skips locked rows: the server ends such a session after a lease.
std::string session_setup(const ServerConfig& cfg) {
  return "SET idle_in_transaction_session_timeout = " + std::to_string(std::max(1000, cfg.lease_s * 1000));
}

}  // namespace

PgStore::PgStore(const ServerConfig& cfg)
    : url_(cfg.database), pool_(cfg.database, pool_size(cfg), session_setup(cfg)), cache_(std::filesystem::path(cfg.data_dir) / "blob-cache") {
  try {
    pg::Connection c(url_);
    pg::migrate(c, cfg.node_id);
  } catch (const pg::SchemaError& e) {
    throw Error(ErrorCode::kIoError, "database " + pg::redact_url(url_) + ": " + e.what());
  } catch (const pg::PgError& e) {
    // Connection errors name the URL already; SQL errors of a migration do not.
    const std::string what = e.what();
    throw Error(ErrorCode::kIoError, what.find(pg::redact_url(url_)) != std::string::npos
                                         ? what
                                         : "database " + pg::redact_url(url_) + ": cannot apply the schema: " + what);
  }
  board_ = std::make_unique<PgJobBoard>(*this, cfg);
}

PgStore::~PgStore() = default;

JobBoard* PgStore::job_board() { return board_.get(); }

void PgStore::with(const std::function<void(pg::Connection&)>& fn) {
  try {
    pool_.run(fn);
  } catch (const pg::PgError& e) {
    if (e.connection_lost())
      throw ServiceError(ServiceCode::kUnavailable, std::string("the database is unavailable, retry later (") + e.what() + ")",
                         {{"retry_after_s", pool_.retry_after_s()}});
    throw Error(ErrorCode::kIoError, std::string("store: ") + e.what());
  }
}

// --- blobs ---

void PgStore::insert_blob(pg::Connection& c, const std::string& sha, std::string_view bytes) {
  const size_t chunks = bytes.empty() ? 1 : (bytes.size() + kChunkBytes - 1) / kChunkBytes;
  for (size_t i = 0; i < chunks; ++i)
    c.exec("INSERT INTO blob_chunks (sha256, idx, data) VALUES ($1, $2, $3) ON CONFLICT DO NOTHING",
           pg::Params().add(sha).add(static_cast<long>(i)).binary(bytes.substr(std::min(bytes.size(), i * kChunkBytes), kChunkBytes)));
  c.exec("INSERT INTO blobs (sha256, bytes, chunks) VALUES ($1, $2, $3) ON CONFLICT DO NOTHING",
         pg::Params().add(sha).add(static_cast<long>(bytes.size())).add(static_cast<long>(chunks)));
}

std::string PgStore::put_blob(std::string_view bytes) {
  std::string sha = sha256_hex(bytes);
  // A blob in this node's cache was read from or written to the database before.
  if (cache_.has(sha)) return sha;
  with([&](pg::Connection& c) {
    if (c.exec("SELECT 1 FROM blobs WHERE sha256 = $1", pg::Params().add(sha)).rows() > 0) return;
    pg::Transaction t(c);
    insert_blob(c, sha, bytes);
    t.commit();
  });
  cache_.put_as(sha, bytes);
  return sha;
}

std::optional<std::string> PgStore::get_blob(const std::string& sha) {
  if (!is_sha256_hex(sha)) return std::nullopt;
  if (auto local = cache_.get(sha)) return local;
  std::optional<std::string> out;
  with([&](pg::Connection& c) {
    pg::Result head = c.exec("SELECT bytes, chunks FROM blobs WHERE sha256 = $1", pg::Params().add(sha));
    if (head.rows() == 0) return;
    const int64_t size = head.i64(0, 0);
    const int chunks = head.i32(0, 1);
    pg::Result r = c.exec("SELECT data FROM blob_chunks WHERE sha256 = $1 ORDER BY idx", pg::Params().add(sha), true);
    if (r.rows() != chunks) throw Error(ErrorCode::kIoError, "store: blob " + sha + " has " + std::to_string(r.rows()) + " of its " + std::to_string(chunks) + " chunks");
    std::string bytes;
    bytes.reserve(static_cast<size_t>(size));
    for (int i = 0; i < r.rows(); ++i) bytes += r.bytes(i, 0);
    if (static_cast<int64_t>(bytes.size()) != size || sha256_hex(bytes) != sha)
      throw Error(ErrorCode::kIoError, "store: blob " + sha + " does not match its hash");
    out = std::move(bytes);
  });
  if (out) cache_.put_as(sha, *out);
  return out;
}

// --- meshes ---

void PgStore::put_mesh(const MeshRecord& m) {
  with([&](pg::Connection& c) {
    c.exec(R"(INSERT INTO meshes (id, name, format, sha256, bytes, created_at, info) VALUES ($1, $2, $3, $4, $5, $6, $7)
              ON CONFLICT (id) DO UPDATE SET name = EXCLUDED.name, format = EXCLUDED.format, sha256 = EXCLUDED.sha256,
                bytes = EXCLUDED.bytes, created_at = EXCLUDED.created_at, info = EXCLUDED.info)",
           pg::Params().add(m.id).binary(m.name).add(m.format).add(m.sha256).add(static_cast<long>(m.bytes)).add(m.created_at).add(dump(m.info)));
  });
}

std::optional<MeshRecord> PgStore::get_mesh(const std::string& id) {
  std::optional<MeshRecord> out;
  with([&](pg::Connection& c) {
    pg::Result r = c.exec(std::string("SELECT ") + kMeshCols + " FROM meshes WHERE id = $1", pg::Params().add(id));
    if (r.rows() > 0) out = mesh_row(r, 0);
  });
  return out;
}

std::vector<MeshRecord> PgStore::list_meshes() {
  std::vector<MeshRecord> out;
  with([&](pg::Connection& c) {
    pg::Result r = c.exec(std::string("SELECT ") + kMeshCols + " FROM meshes ORDER BY seq DESC");
    for (int i = 0; i < r.rows(); ++i) out.push_back(mesh_row(r, i));
  });
  return out;
}

// --- jobs ---

const char* PgStore::job_columns() {
  return "id, mesh_a, mesh_b, features, client, state, stage, progress, attempt, revision, patches_total, patches_done, "
         "stats, error, created_at, updated_at, COALESCE(owner, '')";
}

JobRecord PgStore::job_row(const pg::Result& r, int i) {
  JobRecord j;
  j.id = r.str(i, 0);
  j.mesh_a = r.str(i, 1);
  j.mesh_b = r.str(i, 2);
  j.features = parse_json_column(r.str(i, 3));
  j.client = r.str(i, 4);
  j.state = job_state_from_name(r.str(i, 5));
  j.stage = r.str(i, 6);
  j.progress = r.f64(i, 7);
  j.attempts = r.i32(i, 8);
  j.revision = r.i32(i, 9);
  j.patches_total = r.i32(i, 10);
  j.patches_done = r.i32(i, 11);
  j.stats = parse_json_column(r.str(i, 12));
  j.error = parse_json_column(r.str(i, 13));
  j.created_at = r.str(i, 14);
  j.updated_at = r.str(i, 15);
  j.node = r.str(i, 16);
  return j;
}

void PgStore::put_job(const JobRecord& j) {
  // The whole record (what the Store interface promises); the queue's own columns (lease,
  // backoff) are the board's and stay as they are.
  with([&](pg::Connection& c) {
    c.exec(R"(INSERT INTO jobs (id, mesh_a, mesh_b, features, client, state, stage, progress, attempt, revision,
                patches_total, patches_done, stats, error, created_at, updated_at, owner)
              VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16, NULLIF($17, ''))
              ON CONFLICT (id) DO UPDATE SET mesh_a = EXCLUDED.mesh_a, mesh_b = EXCLUDED.mesh_b, features = EXCLUDED.features,
                client = EXCLUDED.client, state = EXCLUDED.state, stage = EXCLUDED.stage, progress = EXCLUDED.progress,
                attempt = EXCLUDED.attempt, revision = EXCLUDED.revision, patches_total = EXCLUDED.patches_total,
                patches_done = EXCLUDED.patches_done, stats = EXCLUDED.stats, error = EXCLUDED.error,
                created_at = EXCLUDED.created_at, updated_at = EXCLUDED.updated_at, owner = EXCLUDED.owner)",
           pg::Params()
               .add(j.id).add(j.mesh_a).add(j.mesh_b).add(dump(j.features)).add(j.client)
               .add(std::string(job_state_name(j.state))).add(j.stage).add(j.progress).add(j.attempts).add(j.revision)
               .add(j.patches_total).add(j.patches_done).add(dump(j.stats)).add(dump(j.error)).add(j.created_at)
               .add(j.updated_at).add(j.node));
  });
}

std::optional<JobRecord> PgStore::get_job(const std::string& id) {
  std::optional<JobRecord> out;
  with([&](pg::Connection& c) {
    pg::Result r = c.exec(std::string("SELECT ") + job_columns() + " FROM jobs WHERE id = $1", pg::Params().add(id));
    if (r.rows() > 0) out = job_row(r, 0);
  });
  return out;
}

std::vector<JobRecord> PgStore::list_jobs() {
  std::vector<JobRecord> out;
  with([&](pg::Connection& c) {
    pg::Result r = c.exec(std::string("SELECT ") + job_columns() + " FROM jobs ORDER BY seq DESC");
    for (int i = 0; i < r.rows(); ++i) out.push_back(job_row(r, i));
  });
  return out;
}

std::vector<JobRecord> PgStore::jobs_in_state(JobState s) {
  std::vector<JobRecord> out;
  with([&](pg::Connection& c) {
    pg::Result r = c.exec(std::string("SELECT ") + job_columns() + " FROM jobs WHERE state = $1 ORDER BY seq",
                          pg::Params().add(std::string(job_state_name(s))));
    for (int i = 0; i < r.rows(); ++i) out.push_back(job_row(r, i));
  });
  return out;
}

// --- revisions and frames ---

void PgStore::put_revision(const RevisionRecord& r) {
  with([&](pg::Connection& c) {
    c.exec(R"(INSERT INTO revisions (job_id, revision, glb_sha256, drc_sha256, trajectories, created_at)
              VALUES ($1, $2, $3, $4, $5, $6)
              ON CONFLICT (job_id, revision) DO UPDATE SET glb_sha256 = EXCLUDED.glb_sha256, drc_sha256 = EXCLUDED.drc_sha256,
                trajectories = EXCLUDED.trajectories, created_at = EXCLUDED.created_at)",
           pg::Params().add(r.job_id).add(r.revision).add(r.glb_sha256).add(r.drc_sha256).add(dump(r.trajectories)).add(r.created_at));
  });
}

std::optional<RevisionRecord> PgStore::get_revision(const std::string& job_id, int revision) {
  std::optional<RevisionRecord> out;
  with([&](pg::Connection& c) {
    const char* cols = "SELECT job_id, revision, glb_sha256, drc_sha256, trajectories, created_at FROM revisions WHERE job_id = $1";
    pg::Result r = revision > 0 ? c.exec(std::string(cols) + " AND revision = $2", pg::Params().add(job_id).add(revision))
                                : c.exec(std::string(cols) + " ORDER BY revision DESC LIMIT 1", pg::Params().add(job_id));
    if (r.rows() == 0) return;
    out = RevisionRecord{r.str(0, 0), r.i32(0, 1), r.str(0, 2), r.str(0, 3), parse_json_column(r.str(0, 4)), r.str(0, 5)};
  });
  return out;
}

PatchFrameRecord PgStore::frame_row(const pg::Result& r, int i, int c) {
  PatchFrameRecord p{r.i32(i, c), r.str(i, c + 1), {}};
  p.patches = patches_of(r.str(i, c + 2), p.patch);
  return p;
}

void PgStore::put_patch_frame(const std::string& job_id, int revision, const PatchFrameRecord& p) {
  // Replaces the revision's frame of the same first patch (as the SQLite store does); the
  // frame's seq comes from the job's row (locked until commit, so seq and commits agree).
  with([&](pg::Connection& c) {
    pg::Transaction t(c);
    t.exec("DELETE FROM frames WHERE job_id = $1 AND revision = $2 AND patch = $3", pg::Params().add(job_id).add(revision).add(p.patch));
    t.exec(R"(WITH s AS (UPDATE jobs SET frame_seq = frame_seq + 1 WHERE id = $1 RETURNING frame_seq, attempt)
              INSERT INTO frames (job_id, seq, attempt, revision, patch, patches, sha256)
              SELECT $1, s.frame_seq, s.attempt, $2, $3, $4, $5 FROM s)",
           pg::Params().add(job_id).add(revision).add(p.patch).add(nlohmann::json(p.patches.empty() ? std::vector<int>{p.patch} : p.patches).dump()).add(p.sha256));
    t.commit();
  });
}

std::vector<PatchFrameRecord> PgStore::patch_frames(const std::string& job_id, int revision) {
  std::vector<PatchFrameRecord> out;
  with([&](pg::Connection& c) {
    // Previews (revision 0) of the job's current attempt only: an earlier attempt's are stale.
    pg::Result r = c.exec(R"(SELECT DISTINCT ON (f.patch) f.patch, f.sha256, f.patches FROM frames f JOIN jobs j ON j.id = f.job_id
                             WHERE f.job_id = $1 AND f.revision = $2 AND (f.revision > 0 OR f.attempt = j.attempt)
                             ORDER BY f.patch, f.seq DESC)",
                          pg::Params().add(job_id).add(revision));
    for (int i = 0; i < r.rows(); ++i) out.push_back(frame_row(r, i, 0));
  });
  return out;
}

void PgStore::delete_patch_frames(const std::string& job_id, int revision) {
  with([&](pg::Connection& c) {
    c.exec("DELETE FROM frames WHERE job_id = $1 AND revision = $2", pg::Params().add(job_id).add(revision));
  });
}

}  // namespace polymorph::server
