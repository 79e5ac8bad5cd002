#pragma once
// A content-addressed folder of blobs: <root>/<first 2 hex>/<other 62 hex>. The SQLite store's
// blob store, and the local cache of blobs by hash of the PostgreSQL store.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace polymorph::server {

class BlobFolder {
 public:
  /// Creates the folder (and its tmp/ for writes in progress, emptied of crash leftovers).
  /// \throw Error kIoError.
  explicit BlobFolder(std::filesystem::path root);

  /// Writes the bytes under their SHA-256 (nothing when present); returns the hash. Writes go to
  /// a temp file in the same folder, are fsynced, renamed into place, and the folder is fsynced.
  /// \throw Error kIoError.
  std::string put(std::string_view bytes);
  /// The same with the hash already known (the caller vouches for it).
  void put_as(const std::string& sha256, std::string_view bytes);
  std::optional<std::string> get(const std::string& sha256) const;
  bool has(const std::string& sha256) const;

 private:
  std::filesystem::path path_of(const std::string& sha256) const;
  std::filesystem::path root_;
};

/// 64 lowercase hex digits.
bool is_sha256_hex(std::string_view s);

}  // namespace polymorph::server
