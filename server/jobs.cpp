#include "jobs.h"

namespace polymorph::server {

JobManager::JobManager(Store& store, MeshCache& meshes, Metrics& metrics, const ServerConfig& cfg)
    : queue_(store, meshes, metrics, cfg, hub_), board_(store.job_board()) {}

JobManager::~JobManager() { stop(); }

void JobManager::stop() {
  queue_.stop();
  hub_.close_followers();
}

bool JobManager::subscribe(const std::string& id, const std::shared_ptr<StreamSink>& sink, bool follow) {
  if (board_) return board_->subscribe(id, sink, follow);  // any job, run on any node
  if (hub_.attach_live(id, sink, follow)) return true;
  // Finished (or not known here): its replay comes from the Store. When a trajectory update
  // published a newer revision while it was read, it is read again.
  for (;;) {
    auto replay = queue_.stored_replay(id);
    if (!replay) return false;
    if (hub_.attach_finished(*replay, sink, follow)) return true;
  }
}

}  // namespace polymorph::server
