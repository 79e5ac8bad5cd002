#include "pg_schema.h"

#include <algorithm>

namespace polymorph::server::pg {

namespace {
/// pg_advisory_xact_lock key of schema changes ("polymorph" in ASCII, as a bigint).
constexpr const char* kMigrationLock = "8099558241358245234";
}  // namespace

int known_schema_version() { return migrations().empty() ? 0 : migrations().back().version; }

int migrate(Connection& c, const std::string& node_id) {
  const auto& all = migrations();
  for (size_t i = 0; i < all.size(); ++i)
    if (all[i].version != static_cast<int>(i) + 1)
      throw SchemaError(std::string("this build's migrations skip a version at ") + all[i].name);
  Transaction t(c);
  // Released at COMMIT/ROLLBACK; a second node starting now waits here. Only schema changes
  // take it (jobs are owned through leases on their rows, never advisory locks).
  t.exec(std::string("SELECT pg_advisory_xact_lock(") + kMigrationLock + ")");
  t.exec(R"(CREATE TABLE IF NOT EXISTS schema_version (
      version     integer PRIMARY KEY,
      name        text NOT NULL,
      applied_at  timestamptz NOT NULL DEFAULT now(),
      applied_by  text NOT NULL))");
  const int current = t.exec("SELECT COALESCE(max(version), 0) FROM schema_version").i32(0, 0);
  const int known = known_schema_version();
  if (current > known)
    throw SchemaError("the database schema is version " + std::to_string(current) + ", newer than this polymorphd knows (" +
                      std::to_string(known) + "): run the polymorphd release that made it, or a newer one");
  for (const Migration& m : all) {
    if (m.version <= current) continue;
    c.exec_script(m.sql);
    t.exec("INSERT INTO schema_version (version, name, applied_by) VALUES ($1, $2, $3)",
           Params().add(m.version).add(m.name).add(node_id));
  }
  t.commit();
  return std::max(current, known);
}

}  // namespace polymorph::server::pg
