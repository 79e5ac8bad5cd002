#pragma once
// Loaded meshes by id, so that path previews and jobs do not parse uploads again.

#include <list>
#include <memory>
#include <mutex>
#include <string>

#include "engine_bridge.h"
#include "polymorph/io/load.h"
#include "store.h"

namespace polymorph::server {

struct MeshEntry {
  MeshRecord record;
  io::LoadedMesh loaded;
  std::shared_ptr<MeshEngineState> engine;  ///< made on first use
  std::mutex mu;                            ///< guards engine and geometry
  std::string geometry;                     ///< display glb, made on first use
};

/// The LoadOptions polymorphd loads every upload with (uploads and cache misses must agree).
io::LoadOptions load_options_for(const std::string& format);

class MeshCache {
 public:
  MeshCache(Store& store, size_t capacity) : store_(store), capacity_(capacity) {}
  /// The loaded mesh; loads its blob on a miss. \throw ServiceError kNotFound, or the loader's error.
  std::shared_ptr<MeshEntry> get(const std::string& id);
  void put(std::shared_ptr<MeshEntry> entry);

 private:
  Store& store_;
  size_t capacity_;
  std::mutex mu_;
  std::list<std::shared_ptr<MeshEntry>> lru_;  ///< most recent first
};

}  // namespace polymorph::server
