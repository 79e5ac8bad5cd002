#pragma once
// The store the configuration names: PostgreSQL when cfg.database is set (pg_store.h), else
// SQLite and a blob folder in cfg.data_dir (store.h).

#include <memory>

#include "config.h"
#include "store.h"

namespace polymorph::server {

/// Opens it; with a database, fills cfg.node_id when empty (host:pid). \throw Error kIoError
/// naming the folder or the database URL (password hidden) and the cause.
std::unique_ptr<Store> open_store(ServerConfig& cfg);

}  // namespace polymorph::server
