#include "store_open.h"

#include "pg_job_board.h"
#include "pg_store.h"

namespace polymorph::server {

std::unique_ptr<Store> open_store(ServerConfig& cfg) {
  if (cfg.database.empty()) return open_sqlite_store(cfg.data_dir);
  if (cfg.node_id.empty()) cfg.node_id = default_node_id();
  return std::make_unique<PgStore>(cfg);
}

}  // namespace polymorph::server
