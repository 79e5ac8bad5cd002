#pragma once
// Everything a request handler needs: settings, store, caches, pools, jobs, metrics.

#include <memory>
#include <string>

#include "config.h"
#include "jobs.h"
#include "mesh_cache.h"
#include "metrics.h"
#include "store.h"
#include "worker_pool.h"

namespace polymorph::server {

struct App {
  /// Opens the store (cfg.database, else cfg.data_dir), starts the worker pool and the job workers.
  explicit App(ServerConfig cfg);
  ~App();
  void shutdown();

  ServerConfig cfg;
  std::unique_ptr<Store> store;
  Metrics metrics;
  MeshCache meshes;
  WorkerPool pool;
  JobManager jobs;
  double started_ms;
};

}  // namespace polymorph::server
