#include "app.h"

#include "job_board.h"
#include "store_open.h"
#include "util.h"

namespace polymorph::server {

App::App(ServerConfig c)
    : cfg(std::move(c)),
      store(open_store(cfg)),
      meshes(*store, 16),
      pool(cfg.workers, cfg.queue_capacity),
      jobs(*store, meshes, metrics, cfg),
      started_ms(steady_ms()) {
  metrics.set_node(cfg.node_id, cfg.database.empty() ? "sqlite" : "postgresql", cfg.role);
  if (JobBoard* board = store->job_board()) metrics.set_database_probe([board] { return board->database_up(); });
  jobs.start();
}

App::~App() { shutdown(); }

void App::shutdown() {
  jobs.stop();
  pool.stop();
}

}  // namespace polymorph::server
