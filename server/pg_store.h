#pragma once
// The PostgreSQL Store (docs/ARCHITECTURE.md, "Scaling out"): records in tables, blobs as 1 MiB
// bytea chunks by SHA-256 and index with a local disk cache by hash on every node (contents
// never change), and the job board shared by the nodes (pg_job_board.h). Opening it applies the
// schema migrations (pg_schema.h).
//
// Failures: a database that cannot be reached is ServiceError kUnavailable (503 with
// Retry-After) and the pool retries with backoff; an SQL error is Error kIoError.

#include <functional>
#include <memory>
#include <string>

#include "blob_folder.h"
#include "config.h"
#include "pg_conn.h"
#include "pg_pool.h"
#include "store.h"

namespace polymorph::server {

class PgJobBoard;

class PgStore final : public Store {
 public:
  /// Connects to cfg.database, migrates, opens the blob cache in cfg.data_dir.
  /// \throw Error kIoError naming the redacted URL and the cause; pg::SchemaError.
  explicit PgStore(const ServerConfig& cfg);
  ~PgStore() override;

  JobBoard* job_board() override;

  std::string put_blob(std::string_view bytes) override;
  std::optional<std::string> get_blob(const std::string& sha256) override;

  void put_mesh(const MeshRecord& m) override;
  std::optional<MeshRecord> get_mesh(const std::string& id) override;
  std::vector<MeshRecord> list_meshes() override;

  void put_job(const JobRecord& j) override;
  std::optional<JobRecord> get_job(const std::string& id) override;
  std::vector<JobRecord> list_jobs() override;
  std::vector<JobRecord> jobs_in_state(JobState s) override;

  void put_revision(const RevisionRecord& r) override;
  std::optional<RevisionRecord> get_revision(const std::string& job_id, int revision) override;

  void put_patch_frame(const std::string& job_id, int revision, const PatchFrameRecord& p) override;
  std::vector<PatchFrameRecord> patch_frames(const std::string& job_id, int revision) override;
  void delete_patch_frames(const std::string& job_id, int revision) override;

  // For the job board and the stream feed.
  /// Runs fn on a pooled connection; failures become ServiceError kUnavailable / Error kIoError.
  void with(const std::function<void(pg::Connection&)>& fn);
  pg::Pool& pool() { return pool_; }
  const std::string& url() const { return url_; }
  /// The blob's bytes into the local cache only (they are in the database already).
  void cache_blob(const std::string& sha256, std::string_view bytes) { cache_.put_as(sha256, bytes); }

  /// The columns job_row reads, for SELECT and RETURNING lists.
  static const char* job_columns();
  static JobRecord job_row(const pg::Result& r, int row);
  static PatchFrameRecord frame_row(const pg::Result& r, int row, int first_col);
  /// Stores the blob (chunks + row) inside the caller's transaction or connection.
  static void insert_blob(pg::Connection& c, const std::string& sha256, std::string_view bytes);

 private:
  std::string url_;
  pg::Pool pool_;
  BlobFolder cache_;
  std::unique_ptr<PgJobBoard> board_;
};

}  // namespace polymorph::server
