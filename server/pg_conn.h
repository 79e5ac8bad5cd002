#pragma once
// Small RAII wrappers over libpq (Debian's libpq, no ORM): a connection, a result, a
// transaction, parameters sent as text (bytea as binary), LISTEN notifications. Everything
// throws pg::PgError; PgError::connection_lost() tells a broken connection (retry on a new one
// later) from an SQL error.

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

struct pg_conn;
struct pg_result;

namespace polymorph::server::pg {

class PgError : public std::runtime_error {
 public:
  PgError(const std::string& message, std::string sqlstate, bool connection_lost)
      : std::runtime_error(message), sqlstate_(std::move(sqlstate)), lost_(connection_lost) {}
  /// The SQLSTATE of an SQL error ("23505" unique violation, ...); empty when there is none.
  const std::string& sqlstate() const { return sqlstate_; }
  /// The connection is unusable (server gone, network, refused): a new one may work later.
  bool connection_lost() const { return lost_; }

 private:
  std::string sqlstate_;
  bool lost_;
};

/// postgresql:// or postgres:// (what --database takes).
bool is_postgres_url(std::string_view s);
/// The URL with its password (user:password@ or ?password=) replaced by "***", for messages.
std::string redact_url(const std::string& url);
/// Parses the URL as libpq would. \throw PgError (not lost) with libpq's reason and the
/// redacted URL.
void check_url(const std::string& url);

/// One result; values are read in the format they were asked in (text unless binary).
class Result {
 public:
  Result() = default;
  explicit Result(pg_result* r) : r_(r) {}
  ~Result();
  Result(Result&& o) noexcept : r_(o.r_) { o.r_ = nullptr; }
  Result& operator=(Result&& o) noexcept;
  Result(const Result&) = delete;
  Result& operator=(const Result&) = delete;

  int rows() const;
  bool null(int row, int col) const;
  /// A text value ("" for NULL).
  std::string str(int row, int col) const;
  int64_t i64(int row, int col) const;
  int i32(int row, int col) const { return static_cast<int>(i64(row, col)); }
  double f64(int row, int col) const;
  bool boolean(int row, int col) const;  ///< text "t"/"f"
  /// The raw bytes of a value (a bytea asked in binary format).
  std::string bytes(int row, int col) const;
  /// Rows an INSERT/UPDATE/DELETE touched.
  long affected() const;

 private:
  pg_result* r_ = nullptr;
};

/// Statement parameters: text values or NULL; bytea values go in binary format.
class Params {
 public:
  Params& text(std::string v);
  Params& null();
  Params& i64(int64_t v) { return text(std::to_string(v)); }
  Params& f64(double v);
  Params& boolean(bool v) { return text(v ? "t" : "f"); }
  Params& binary(std::string_view bytes);
  /// Convenience: Params().add("a").add(3)
  Params& add(const std::string& v) { return text(v); }
  Params& add(const char* v) { return text(v); }
  Params& add(int v) { return i64(v); }
  Params& add(long v) { return i64(v); }
  Params& add(long long v) { return i64(v); }
  Params& add(double v) { return f64(v); }
  Params& add(bool v) { return boolean(v); }

  size_t size() const { return values_.size(); }

 private:
  friend class Connection;
  std::vector<std::string> values_;
  std::vector<bool> is_null_, is_binary_;
};

struct Notification {
  std::string channel;
  std::string payload;
};

class Connection {
 public:
  /// Connects (within 5 s, with TCP keepalives, unless the URL says otherwise).
  /// \throw PgError (lost) naming the redacted URL and libpq's reason.
  explicit Connection(const std::string& url);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  /// One statement with parameters $1..$n. `binary_result`: every column in binary format.
  Result exec(const std::string& sql, const Params& params = {}, bool binary_result = false);
  /// Several statements without parameters (a migration script).
  void exec_script(const std::string& sql);
  /// The connection is usable (no error has broken it).
  bool ok() const;
  /// An idle connection the server has closed meanwhile (it restarted, the connection was
  /// terminated): looks at the socket without blocking.
  bool closed_by_server();
  const std::string& url() const { return url_; }

  /// LISTEN support: the socket to wait on, and the notifications received so far (reads
  /// what the socket has; never blocks). \throw PgError (lost) when the connection broke.
  int socket() const;
  std::vector<Notification> notifications();

 private:
  [[noreturn]] void fail(const std::string& what, pg_result* r);
  pg_conn* c_ = nullptr;
  std::string url_;
};

/// BEGIN on construction, ROLLBACK on destruction unless committed.
class Transaction {
 public:
  explicit Transaction(Connection& c);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  Result exec(const std::string& sql, const Params& params = {}, bool binary_result = false) {
    return c_.exec(sql, params, binary_result);
  }
  void commit();

 private:
  Connection& c_;
  bool done_ = false;
};

}  // namespace polymorph::server::pg
