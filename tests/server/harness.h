#pragma once
// Test harness for polymorphd: start the daemon on a free port with a temp data dir, talk to it
// with a Beast HTTP/WebSocket client over real sockets on 127.0.0.1.
//
// The same suites run on PostgreSQL (ctest names pg.*): POLYMORPH_TEST_PG_STATE then names the
// folder of the cluster tests/server/pg_cluster started, every data dir gets a database of its
// own (pg_database_for), and Daemon passes --database and a short --lease-seconds.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "pg_conn.h"
#include "util.h"

namespace polymorph::test {

namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;
using tcp = boost::asio::ip::tcp;

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// A fresh folder under the temp dir, removed at the end.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (std::filesystem::temp_directory_path() / "polymorphd-test-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

/// The folder of the PostgreSQL test cluster; empty when the suites run on SQLite.
inline std::string pg_state() {
  const char* s = std::getenv("POLYMORPH_TEST_PG_STATE");
  return s ? s : "";
}
inline bool on_postgres() { return !pg_state().empty(); }

/// The test cluster's URL with database `db` (default: the cluster's own postgres database).
/// Throws when the cluster is not there (tests/server/pg_cluster start writes the reason).
inline std::string pg_url(const std::string& db = "") {
  const std::string state = pg_state();
  std::ifstream absent(state + "/absent");
  if (absent) {
    std::stringstream why;
    why << absent.rdbuf();
    throw std::runtime_error("no PostgreSQL test cluster: " + why.str());
  }
  std::ifstream in(state + "/url");
  std::string url;
  if (!in || !std::getline(in, url) || url.empty()) throw std::runtime_error("no PostgreSQL test cluster URL in " + state + "/url");
  if (db.empty()) return url;
  // postgresql://[authority]/postgres?params -> .../db?params
  const size_t path = url.find('/', url.find("://") + 3);
  const size_t q = url.find('?', path);
  return url.substr(0, path + 1) + db + (q == std::string::npos ? "" : url.substr(q));
}

/// A database of its own for `key` (a data dir: a daemon restarted on the same dir finds its
/// records again), made on first use. \throw when the cluster is absent.
inline std::string pg_database_for(const std::string& key) {
  const std::string db = "pmt_" + polymorph::server::sha256_hex(key).substr(0, 20);
  polymorph::server::pg::Connection c(pg_url());
  if (c.exec("SELECT 1 FROM pg_database WHERE datname = $1", polymorph::server::pg::Params().add(db)).rows() == 0) {
    try {
      c.exec("CREATE DATABASE " + db + " STRATEGY FILE_COPY");  // no WAL copy of the template (fast, small)
    } catch (const polymorph::server::pg::PgError& e) {
      if (e.sqlstate() != "42P04") throw;  // made meanwhile by another process: fine
    }
  }
  return pg_url(db);
}

/// Removes the database of `key` (tests that start over on the same name).
inline void pg_drop_database_for(const std::string& key) {
  const std::string db = "pmt_" + polymorph::server::sha256_hex(key).substr(0, 20);
  polymorph::server::pg::Connection c(pg_url());
  c.exec("DROP DATABASE IF EXISTS " + db + " WITH (FORCE)");
}

/// polymorphd as a child process. Port 0: it picks a free port and prints it.
class Daemon {
 public:
  Daemon(std::string data_dir, std::vector<std::string> extra = {}) : data_dir_(std::move(data_dir)), extra_(std::move(extra)) {
    start();
  }
  ~Daemon() { stop(); }

  void start() {
    std::filesystem::create_directories(data_dir_);
    int fds[2];
    if (pipe(fds) != 0) throw std::runtime_error("pipe failed");
    std::vector<std::string> args = {POLYMORPHD, "--port", "0", "--data-dir", data_dir_};
    if (on_postgres() && std::find(extra_.begin(), extra_.end(), "--database") == extra_.end()) {
      // On PostgreSQL a job left running by a killed daemon runs again when its lease has run out.
      args.insert(args.end(), {"--database", pg_database_for(data_dir_), "--lease-seconds", "2"});
    }
    args.insert(args.end(), extra_.begin(), extra_.end());
    const std::string log = data_dir_ + "/polymorphd.log";
    pid_ = fork();
    if (pid_ == 0) {
      dup2(fds[1], 1);
      int lf = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (lf >= 0) dup2(lf, 2);
      close(fds[0]);
      close(fds[1]);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    close(fds[1]);
    out_ = fds[0];
    // Wait for "polymorphd listening on http://127.0.0.1:PORT/".
    std::string line;
    auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (line.find('\n') == std::string::npos) {
      if (std::chrono::steady_clock::now() > deadline) throw std::runtime_error("polymorphd did not start: " + log_text());
      pollfd p{out_, POLLIN, 0};
      if (poll(&p, 1, 200) <= 0) continue;
      char buf[256];
      ssize_t n = read(out_, buf, sizeof buf);
      if (n <= 0) throw std::runtime_error("polymorphd exited at start: " + log_text());
      line.append(buf, static_cast<size_t>(n));
    }
    auto at = line.find("127.0.0.1:");
    if (at == std::string::npos) throw std::runtime_error("unexpected start line: " + line);
    port_ = std::stoi(line.substr(at + 10));
  }

  /// SIGTERM and wait; returns the exit status.
  int stop() {
    if (pid_ <= 0) return 0;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    close(out_);
    return status;
  }

  /// kill -9: no chance to clean up.
  void kill9() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    close(out_);
  }

  /// Sends a signal (SIGSTOP / SIGCONT: a node that stalls and comes back).
  void signal(int sig) {
    if (pid_ > 0) kill(pid_, sig);
  }
  int port() const { return port_; }
  std::string log_text() const {
    try {
      return read_bytes(data_dir_ + "/polymorphd.log");
    } catch (...) {
      return "(no log)";
    }
  }

 private:
  std::string data_dir_;
  std::vector<std::string> extra_;
  pid_t pid_ = -1;
  int out_ = -1;
  int port_ = 0;
};

inline void set_socket_timeouts(tcp::socket& s, int seconds) {
  timeval tv{seconds, 0};
  setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(s.native_handle(), SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
}

struct HttpAnswer {
  unsigned status = 0;
  std::string body;
  std::map<std::string, std::string> headers;  ///< lower-case names
  nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
  std::string header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? "" : it->second;
  }
};

using Headers = std::vector<std::pair<std::string, std::string>>;

inline HttpAnswer http_call(int port, http::verb verb, const std::string& target, const std::string& body = "",
                            const std::string& content_type = "", const Headers& headers = {}) {
  net::io_context ioc;
  tcp::socket sock(ioc);
  sock.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)));
  set_socket_timeouts(sock, 120);
  http::request<http::string_body> req{verb, target, 11};
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  req.set(http::field::user_agent, "polymorphd-test");
  if (!content_type.empty()) req.set(http::field::content_type, content_type);
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = body;
  req.prepare_payload();
  beast::error_code ec;
  http::write(sock, req, ec);  // the server may answer (413) and close before reading everything
  beast::flat_buffer buf;
  http::response_parser<http::string_body> parser;
  parser.body_limit(1ull << 32);
  http::read(sock, buf, parser, ec);
  if (ec) throw std::runtime_error("HTTP " + std::string(http::to_string(verb)) + " " + target + ": " + ec.message());
  HttpAnswer a;
  auto res = parser.release();
  a.status = res.result_int();
  a.body = std::move(res.body());
  for (const auto& f : res) {
    std::string name(f.name_string());
    for (auto& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    a.headers[name] = std::string(f.value());
  }
  sock.shutdown(tcp::socket::shutdown_both, ec);
  return a;
}

inline HttpAnswer get(int port, const std::string& target, const Headers& h = {}) {
  return http_call(port, http::verb::get, target, "", "", h);
}
inline HttpAnswer post_json(int port, const std::string& target, const nlohmann::json& body, const Headers& h = {}) {
  return http_call(port, http::verb::post, target, body.dump(), "application/json", h);
}

struct WsMessage {
  bool text = true;
  std::string data;
};

/// A WebSocket client reading every message until the server closes.
class WsClient {
 public:
  WsClient(int port, const std::string& target, const Headers& headers = {}) : ws_(ioc_) {
    ws_.next_layer().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)));
    set_socket_timeouts(ws_.next_layer(), 300);
    ws_.set_option(websocket::stream_base::decorator([headers](websocket::request_type& req) {
      for (const auto& [k, v] : headers) req.set(k, v);
    }));
    ws_.handshake("127.0.0.1:" + std::to_string(port), target);
  }
  /// Next message; false when the server closed the stream normally.
  bool read(WsMessage& m) {
    beast::flat_buffer buf;
    beast::error_code ec;
    if (timeout_s_ > 0) {
      // A deadline: the server pings an idle stream and Beast answers, so a socket timeout
      // alone would never fire on a stream that stays open but silent.
      bool done = false;
      ws_.async_read(buf, [&](beast::error_code e, std::size_t) {
        ec = e;
        done = true;
      });
      ioc_.restart();
      ioc_.run_for(std::chrono::seconds(timeout_s_));
      if (!done) {
        beast::error_code ignored;
        ws_.next_layer().cancel(ignored);
        ioc_.restart();
        ioc_.run();
        throw std::runtime_error("websocket read: no message within " + std::to_string(timeout_s_) + " s");
      }
    } else {
      ws_.read(buf, ec);
    }
    if (ec == websocket::error::closed) {
      close_reason_ = ws_.reason().code;
      return false;
    }
    if (ec) throw std::runtime_error("websocket read: " + ec.message());
    m.text = ws_.got_text();
    m.data = beast::buffers_to_string(buf.data());
    return true;
  }
  std::vector<WsMessage> read_all() {
    std::vector<WsMessage> out;
    WsMessage m;
    while (read(m)) out.push_back(m);
    return out;
  }
  int close_reason() const { return close_reason_; }
  /// Seconds read() may wait for the next message before it throws (0: no deadline).
  void set_timeout(int seconds) { timeout_s_ = seconds; }
  /// Closes the stream from the client side (1000) and reads until the server's close.
  void close() {
    beast::error_code ec;
    ws_.close(websocket::close_code::normal, ec);
  }

 private:
  net::io_context ioc_;
  websocket::stream<tcp::socket> ws_;
  int close_reason_ = -1;
  int timeout_s_ = 0;
};

/// Fields of one binary stream frame (proto/stream-frames.md).
struct Frame {
  int patch = -1, patches_total = 0, revision = 0;
  std::string payload;
};

inline uint32_t le32(const std::string& s, size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= uint32_t(static_cast<unsigned char>(s[at + static_cast<size_t>(i)])) << (8 * i);
  return v;
}

/// Parses frames back to back (one WebSocket message, or result.drc). Throws on a bad layout.
inline std::vector<Frame> parse_frames(const std::string& bytes) {
  std::vector<Frame> out;
  size_t at = 0;
  while (at < bytes.size()) {
    if (bytes.size() - at < 24 || bytes.compare(at, 4, "PMPF") != 0) throw std::runtime_error("bad frame magic at " + std::to_string(at));
    uint32_t vk = le32(bytes, at + 4);
    if ((vk & 0xffff) != 1 || (vk >> 16) != 1) throw std::runtime_error("bad frame version/kind");
    Frame f;
    f.patch = static_cast<int>(le32(bytes, at + 8));
    f.patches_total = static_cast<int>(le32(bytes, at + 12));
    f.revision = static_cast<int>(le32(bytes, at + 16));
    size_t n = le32(bytes, at + 20);
    if (bytes.size() - at - 24 < n) throw std::runtime_error("frame payload runs past the end");
    f.payload = bytes.substr(at + 24, n);
    at += 24 + n;
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace polymorph::test
