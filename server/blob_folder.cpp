#include "blob_folder.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "polymorph/core/error.h"
#include "util.h"

namespace polymorph::server {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void io_fail(const std::string& what) {
  throw Error(ErrorCode::kIoError, what + ": " + std::strerror(errno));
}

/// Writes all bytes to fd. \throw kIoError.
void write_all(int fd, std::string_view bytes, const std::string& path) {
  size_t off = 0;
  while (off < bytes.size()) {
    ssize_t n = ::write(fd, bytes.data() + off, bytes.size() - off);
    if (n < 0) {
      if (errno == EINTR) continue;
      io_fail("cannot write " + path);
    }
    off += static_cast<size_t>(n);
  }
}

void fsync_dir(const fs::path& dir) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) io_fail("cannot open folder " + dir.string());
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

bool is_sha256_hex(std::string_view s) {
  if (s.size() != 64) return false;
  for (char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  return true;
}

BlobFolder::BlobFolder(fs::path root) : root_(std::move(root)) {
  std::error_code ec;
  fs::create_directories(root_ / "tmp", ec);
  if (ec) throw Error(ErrorCode::kIoError, "cannot create " + root_.string() + ": " + ec.message());
  // Leftovers of writes interrupted by a crash.
  for (auto& e : fs::directory_iterator(root_ / "tmp", ec)) fs::remove(e.path(), ec);
}

fs::path BlobFolder::path_of(const std::string& sha) const { return root_ / sha.substr(0, 2) / sha.substr(2); }

std::string BlobFolder::put(std::string_view bytes) {
  std::string sha = sha256_hex(bytes);
  put_as(sha, bytes);
  return sha;
}

void BlobFolder::put_as(const std::string& sha, std::string_view bytes) {
  if (!is_sha256_hex(sha)) throw Error(ErrorCode::kInternal, "blob key '" + sha.substr(0, 80) + "' is not a SHA-256");
  fs::path final_path = path_of(sha);
  fs::path dir = final_path.parent_path();
  std::error_code ec;
  if (fs::exists(final_path, ec) && fs::file_size(final_path, ec) == bytes.size()) return;
  fs::create_directories(dir, ec);
  if (ec) throw Error(ErrorCode::kIoError, "cannot create " + dir.string() + ": " + ec.message());
  fs::path tmp = root_ / "tmp" / (sha + "." + random_id());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) io_fail("cannot create " + tmp.string());
  try {
    write_all(fd, bytes, tmp.string());
    if (::fsync(fd) != 0) io_fail("cannot fsync " + tmp.string());
  } catch (...) {
    ::close(fd);
    fs::remove(tmp, ec);
    throw;
  }
  ::close(fd);
  if (::rename(tmp.c_str(), final_path.c_str()) != 0) {
    fs::remove(tmp, ec);
    io_fail("cannot rename into " + final_path.string());
  }
  fsync_dir(dir);
}

std::optional<std::string> BlobFolder::get(const std::string& sha) const {
  if (!is_sha256_hex(sha)) return std::nullopt;
  std::ifstream in(path_of(sha), std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool BlobFolder::has(const std::string& sha) const {
  std::error_code ec;
  return is_sha256_hex(sha) && fs::exists(path_of(sha), ec);
}

}  // namespace polymorph::server
