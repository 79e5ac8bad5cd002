#include "app.h"

#include "util.h"

namespace polymorph::server {

App::App(ServerConfig c)
    : cfg(std::move(c)),
      store(open_sqlite_store(cfg.data_dir)),
      meshes(*store, 16),
      pool(cfg.workers, cfg.queue_capacity),
      jobs(*store, meshes, metrics, cfg),
      started_ms(steady_ms()) {
  jobs.start();
}

App::~App() { shutdown(); }

void App::shutdown() {
  jobs.stop();
  pool.stop();
}

}  // namespace polymorph::server
