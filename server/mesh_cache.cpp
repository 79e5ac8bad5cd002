#include "mesh_cache.h"

#include "service_error.h"

namespace polymorph::server {

io::LoadOptions load_options_for(const std::string& format) {
  io::LoadOptions opt;
  opt.format = format.empty() ? io::MeshFormat::kAuto : io::format_from_name(format);
  return opt;
}

std::shared_ptr<MeshEntry> MeshCache::get(const std::string& id) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (auto it = lru_.begin(); it != lru_.end(); ++it)
      if ((*it)->record.id == id) {
        auto e = *it;
        lru_.erase(it);
        lru_.push_front(e);
        return e;
      }
  }
  auto rec = store_.get_mesh(id);
  if (!rec) throw ServiceError(ServiceCode::kNotFound, "mesh " + id + " not found", {{"mesh", id}});
  auto bytes = store_.get_blob(rec->sha256);
  if (!bytes) throw Error(ErrorCode::kIoError, "blob " + rec->sha256 + " of mesh " + id + " is missing from the store");
  auto e = std::make_shared<MeshEntry>();
  e->record = *rec;
  e->loaded = io::load_mesh(*bytes, load_options_for(rec->format));
  put(e);
  return e;
}

void MeshCache::put(std::shared_ptr<MeshEntry> entry) {
  std::lock_guard<std::mutex> lock(mu_);
  for (auto it = lru_.begin(); it != lru_.end(); ++it)
    if ((*it)->record.id == entry->record.id) {
      lru_.erase(it);
      break;
    }
  lru_.push_front(std::move(entry));
  while (lru_.size() > capacity_) lru_.pop_back();
}

}  // namespace polymorph::server
