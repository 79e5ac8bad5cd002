#pragma once
// The durable state of polymorphd: meshes, jobs, result revisions and patch frames as records,
// and their bytes as content-addressed blobs. `Store` is the interface; `open_sqlite_store`
// gives the embedded backend (SQLite records + a blob folder), `open_store` (store_open.h) the
// one the configuration names (SQLite, or PostgreSQL shared by several nodes: pg_store.h).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace polymorph::server {

struct MeshRecord {
  std::string id;
  std::string name;
  std::string format;      ///< obj, off, ply, glb, gltf
  std::string sha256;      ///< blob of the uploaded bytes
  int64_t bytes = 0;
  std::string created_at;
  nlohmann::json info;     ///< the `polymorph info` fields
};

enum class JobState { kQueued, kRunning, kDone, kFailed, kCanceled };
std::string_view job_state_name(JobState s);
JobState job_state_from_name(std::string_view s);  ///< \throw Error kInternal for unknown names
inline bool is_terminal(JobState s) { return s == JobState::kDone || s == JobState::kFailed || s == JobState::kCanceled; }

struct JobRecord {
  std::string id;
  std::string mesh_a, mesh_b;
  nlohmann::json features;         ///< the feature file as submitted
  std::string client;              ///< remote address that submitted it
  JobState state = JobState::kQueued;
  std::string stage;               ///< empty when not started
  double progress = 0.0;
  int attempts = 0;
  int revision = 0;                ///< newest result revision, 0 = none
  int patches_total = -1;          ///< -1 = unknown yet
  int patches_done = 0;
  nlohmann::json stats;            ///< null until done
  nlohmann::json error;            ///< null or {code, message, details}
  std::string created_at, updated_at;
  std::string node;                ///< node (--node-id) of the newest attempt; PostgreSQL store only
};

struct RevisionRecord {
  std::string job_id;
  int revision = 0;
  std::string glb_sha256;          ///< result.glb blob
  std::string drc_sha256;          ///< result.drc blob (every patch frame back to back)
  nlohmann::json trajectories;     ///< settings that produced it (null for the first)
  std::string created_at;
};

struct PatchFrameRecord {
  int patch = 0;                   ///< the frame's first patch (the envelope's `patch`)
  std::string sha256;              ///< blob of the binary frame (envelope + payload)
  std::vector<int> patches{};      ///< every patch of a batched frame, in order; empty = {patch}
};

class JobBoard;

class Store {
 public:
  virtual ~Store() = default;

  /// The job queue shared by the nodes of a PostgreSQL store (job_board.h); null for a store
  /// of one process, whose queue JobQueue keeps in memory.
  virtual JobBoard* job_board() { return nullptr; }

  // blobs (content-addressed: the key is sha256 of the bytes; writes are atomic)
  virtual std::string put_blob(std::string_view bytes) = 0;
  virtual std::optional<std::string> get_blob(const std::string& sha256) = 0;

  virtual void put_mesh(const MeshRecord& m) = 0;
  virtual std::optional<MeshRecord> get_mesh(const std::string& id) = 0;
  virtual std::vector<MeshRecord> list_meshes() = 0;  ///< newest first

  /// Inserts or replaces the whole record.
  virtual void put_job(const JobRecord& j) = 0;
  virtual std::optional<JobRecord> get_job(const std::string& id) = 0;
  virtual std::vector<JobRecord> list_jobs() = 0;     ///< newest first
  virtual std::vector<JobRecord> jobs_in_state(JobState s) = 0;  ///< oldest first

  virtual void put_revision(const RevisionRecord& r) = 0;
  /// revision <= 0: the newest.
  virtual std::optional<RevisionRecord> get_revision(const std::string& job_id, int revision) = 0;

  virtual void put_patch_frame(const std::string& job_id, int revision, const PatchFrameRecord& p) = 0;
  /// Frames of one revision, by first patch (a batched frame is one record naming its patches).
  virtual std::vector<PatchFrameRecord> patch_frames(const std::string& job_id, int revision) = 0;
  virtual void delete_patch_frames(const std::string& job_id, int revision) = 0;
};

/// SQLite database `<dir>/polymorph.db` and blobs under `<dir>/blobs/ab/cdef...`.
/// Creates the folder and schema when missing. \throw Error kIoError.
std::unique_ptr<Store> open_sqlite_store(const std::string& dir);

}  // namespace polymorph::server
