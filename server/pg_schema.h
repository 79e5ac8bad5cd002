#pragma once
// The PostgreSQL schema of polymorphd: migrations versioned in the repository
// (server/migrations/NNN_name.sql, embedded at build time) and applied on start.

#include <string>
#include <vector>

#include "pg_conn.h"

namespace polymorph::server::pg {

struct Migration {
  int version;       ///< NNN of the file name; versions are 1, 2, 3, ... without gaps
  const char* name;  ///< file name
  const char* sql;
};

/// Every migration this binary has, in version order.
const std::vector<Migration>& migrations();
/// The newest schema version this binary knows.
int known_schema_version();

/// The database's schema is newer than this binary knows (or its history is not ours).
struct SchemaError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Brings the schema up to date in one transaction: an advisory transaction lock serializes
/// nodes that start at once (the second waits, then finds the work done), `schema_version`
/// records each applied migration. Returns the version now in place. \throw SchemaError when
/// the database is newer than this binary; PgError (nothing applied) on a failure.
int migrate(Connection& c, const std::string& node_id);

}  // namespace polymorph::server::pg
