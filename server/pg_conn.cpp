#include "pg_conn.h"

#include <libpq-fe.h>
#include <poll.h>

#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace polymorph::server::pg {

namespace {

/// SQLSTATE classes that mean the connection (not the statement) failed.
bool lost_state(const std::string& state) {
  return state.rfind("08", 0) == 0 || state == "57P01" || state == "57P02" || state == "57P03";
}

std::string trimmed(const char* s) {
  std::string out = s ? s : "";
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return out;
}

}  // namespace

bool is_postgres_url(std::string_view s) { return s.rfind("postgresql://", 0) == 0 || s.rfind("postgres://", 0) == 0; }

std::string redact_url(const std::string& url) {
  std::string out = url;
  const size_t scheme = out.find("://");
  if (scheme != std::string::npos) {
    const size_t start = scheme + 3;
    const size_t end = std::min(out.find_first_of("/?", start), out.size());
    const size_t at = out.rfind('@', end);
    if (at != std::string::npos && at >= start) {
      const size_t colon = out.find(':', start);
      if (colon != std::string::npos && colon < at) out.replace(colon + 1, at - colon - 1, "***");
    }
  }
  // ?password=... or &password=...
  for (size_t q = out.find('?'); q != std::string::npos;) {
    size_t key = q + 1;
    size_t amp = out.find('&', key);
    const size_t stop = amp == std::string::npos ? out.size() : amp;
    if (out.compare(key, 9, "password=") == 0 && key + 9 <= stop) {
      out.replace(key + 9, stop - key - 9, "***");
      amp = out.find('&', key);
    }
    q = amp;
  }
  return out;
}

void check_url(const std::string& url) {
  if (!is_postgres_url(url))
    throw PgError("database URL " + redact_url(url) + " must start with postgresql:// (or postgres://)", "", false);
  char* err = nullptr;
  PQconninfoOption* opts = PQconninfoParse(url.c_str(), &err);
  if (!opts) {
    std::string why = trimmed(err ? err : "out of memory");
    PQfreemem(err);
    throw PgError("bad database URL " + redact_url(url) + ": " + why, "", false);
  }
  PQconninfoFree(opts);
}

// --- Result ---

Result::~Result() {
  if (r_) PQclear(r_);
}

Result& Result::operator=(Result&& o) noexcept {
  if (this != &o) {
    if (r_) PQclear(r_);
    r_ = o.r_;
    o.r_ = nullptr;
  }
  return *this;
}

int Result::rows() const { return r_ ? PQntuples(r_) : 0; }

bool Result::null(int row, int col) const { return PQgetisnull(r_, row, col) != 0; }

std::string Result::str(int row, int col) const {
  if (null(row, col)) return {};
  return std::string(PQgetvalue(r_, row, col), static_cast<size_t>(PQgetlength(r_, row, col)));
}

int64_t Result::i64(int row, int col) const {
  if (null(row, col)) return 0;
  const char* v = PQgetvalue(r_, row, col);
  int64_t x = 0;
  std::from_chars(v, v + PQgetlength(r_, row, col), x);
  return x;
}

double Result::f64(int row, int col) const {
  if (null(row, col)) return 0;
  return std::strtod(PQgetvalue(r_, row, col), nullptr);
}

bool Result::boolean(int row, int col) const { return !null(row, col) && PQgetvalue(r_, row, col)[0] == 't'; }

std::string Result::bytes(int row, int col) const { return str(row, col); }

long Result::affected() const {
  const char* n = r_ ? PQcmdTuples(r_) : "";
  return n && *n ? std::strtol(n, nullptr, 10) : 0;
}

// --- Params ---

Params& Params::text(std::string v) {
  values_.push_back(std::move(v));
  is_null_.push_back(false);
  is_binary_.push_back(false);
  return *this;
}

Params& Params::null() {
  values_.emplace_back();
  is_null_.push_back(true);
  is_binary_.push_back(false);
  return *this;
}

Params& Params::f64(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return text(buf);
}

Params& Params::binary(std::string_view bytes) {
  values_.emplace_back(bytes);
  is_null_.push_back(false);
  is_binary_.push_back(true);
  return *this;
}

// --- Connection ---

Connection::Connection(const std::string& url) : url_(url) {
  check_url(url);
  // Defaults a URL may override: give up connecting after 5 s, and notice a database host that
  // vanished without closing its connections (keepalives, TCP user timeout) within ~15 s instead
  // of the system's hours.
  const char* keys[] = {"connect_timeout", "keepalives", "keepalives_idle", "keepalives_interval", "keepalives_count",
                        "tcp_user_timeout", "application_name", "dbname", nullptr};
  const char* values[] = {"5", "1", "5", "2", "3", "15000", "polymorphd", url.c_str(), nullptr};
  c_ = PQconnectdbParams(keys, values, 1);
  if (!c_) throw PgError("cannot connect to " + redact_url(url) + ": out of memory", "", true);
  if (PQstatus(c_) != CONNECTION_OK) {
    std::string why = trimmed(PQerrorMessage(c_));
    PQfinish(c_);
    c_ = nullptr;
    throw PgError("cannot connect to " + redact_url(url) + ": " + why, "", true);
  }
  // Quiet NOTICEs (IF NOT EXISTS ...) instead of libpq printing them on stderr.
  PQsetNoticeProcessor(c_, [](void*, const char*) {}, nullptr);
}

Connection::~Connection() {
  if (c_) PQfinish(c_);
}

bool Connection::ok() const { return c_ && PQstatus(c_) == CONNECTION_OK; }

bool Connection::closed_by_server() {
  if (!ok()) return true;
  pollfd p{PQsocket(c_), POLLIN, 0};
  if (::poll(&p, 1, 0) <= 0) return false;  // nothing to read: as it was
  // Something arrived on an idle connection: an error before the close, or EOF.
  return PQconsumeInput(c_) == 0 || PQstatus(c_) != CONNECTION_OK;
}

void Connection::fail(const std::string& what, pg_result* r) {
  std::string state;
  std::string msg;
  if (r) {
    const char* s = PQresultErrorField(r, PG_DIAG_SQLSTATE);
    state = s ? s : "";
    msg = trimmed(PQresultErrorMessage(r));
    PQclear(r);
  }
  if (msg.empty()) msg = trimmed(PQerrorMessage(c_));
  // Errors the server sent carry an SQLSTATE; one without it was made by libpq itself (the
  // connection broke: "server closed the connection unexpectedly", a timeout).
  const bool lost = PQstatus(c_) != CONNECTION_OK || lost_state(state) || state.empty();
  throw PgError(what + ": " + msg, state, lost);
}

Result Connection::exec(const std::string& sql, const Params& p, bool binary_result) {
  const int n = static_cast<int>(p.values_.size());
  std::vector<const char*> values(static_cast<size_t>(n));
  std::vector<int> lengths(static_cast<size_t>(n)), formats(static_cast<size_t>(n));
  for (size_t i = 0; i < static_cast<size_t>(n); ++i) {
    values[i] = p.is_null_[i] ? nullptr : p.values_[i].data();
    lengths[i] = static_cast<int>(p.values_[i].size());
    formats[i] = p.is_binary_[i] ? 1 : 0;
  }
  pg_result* r = PQexecParams(c_, sql.c_str(), n, nullptr, values.data(), lengths.data(), formats.data(), binary_result ? 1 : 0);
  if (!r) fail("database", nullptr);
  const ExecStatusType st = PQresultStatus(r);
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) fail("database", r);
  return Result(r);
}

void Connection::exec_script(const std::string& sql) {
  pg_result* r = PQexec(c_, sql.c_str());
  if (!r) fail("database", nullptr);
  const ExecStatusType st = PQresultStatus(r);
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) fail("database", r);
  PQclear(r);
}

int Connection::socket() const { return PQsocket(c_); }

std::vector<Notification> Connection::notifications() {
  if (PQconsumeInput(c_) == 0 || PQstatus(c_) != CONNECTION_OK)
    throw PgError("database: " + trimmed(PQerrorMessage(c_)), "", true);
  std::vector<Notification> out;
  while (PGnotify* n = PQnotifies(c_)) {
    out.push_back({n->relname ? n->relname : "", n->extra ? n->extra : ""});
    PQfreemem(n);
  }
  return out;
}

// --- Transaction ---

Transaction::Transaction(Connection& c) : c_(c) { c_.exec("BEGIN"); }

Transaction::~Transaction() {
  if (done_ || !c_.ok()) return;
  try {
    c_.exec("ROLLBACK");
  } catch (...) {
  }
}

void Transaction::commit() {
  c_.exec("COMMIT");
  done_ = true;
}

}  // namespace polymorph::server::pg
