#pragma once
// A thin RAII layer over libpq, in the shape of storage/sqlite.hpp: a connection whose
// statements are prepared once (by their SQL text) and reused, results that free themselves,
// and a transaction that rolls back unless committed. Parameters and results travel as text;
// a double is written as its shortest exact decimal, and PostgreSQL (12 and later) answers
// the same way, so a value comes back bit for bit.
//
// Thread safety: a connection belongs to one thread at a time; the store above serializes
// access with a mutex.
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

struct pg_conn;
struct pg_result;

namespace sanrl::storage {

class PostgresError : public std::runtime_error {
 public:
  PostgresError(std::string sqlstate, const std::string& what) : std::runtime_error(what), sqlstate_(std::move(sqlstate)) {}
  // The SQLSTATE code ("23505" for a unique violation), "" when the connection itself failed.
  [[nodiscard]] const std::string& sqlstate() const { return sqlstate_; }

 private:
  std::string sqlstate_;
};

// One parameter of a statement: its text, or SQL NULL.
class PgParam {
 public:
  PgParam(std::int64_t value);  // NOLINT(google-explicit-constructor): parameters read as a list
  PgParam(double value);        // NOLINT(google-explicit-constructor)
  PgParam(std::string_view value) : text_(value) {}  // NOLINT(google-explicit-constructor)
  PgParam(const std::string& value) : text_(value) {}  // NOLINT(google-explicit-constructor)
  PgParam(const char* value) : text_(value) {}  // NOLINT(google-explicit-constructor)
  PgParam(std::nullopt_t) {}  // NOLINT(google-explicit-constructor): SQL NULL
  [[nodiscard]] const char* c_str() const { return text_ ? text_->c_str() : nullptr; }

 private:
  std::optional<std::string> text_;
};

class PgResult {
 public:
  explicit PgResult(pg_result* r) : r_(r) {}
  [[nodiscard]] int rows() const;
  [[nodiscard]] bool is_null(int row, int column) const;
  [[nodiscard]] std::string text(int row, int column) const;
  [[nodiscard]] std::int64_t int64(int row, int column) const;
  [[nodiscard]] double real(int row, int column) const;
  // The count of an INSERT, UPDATE or DELETE.
  [[nodiscard]] std::int64_t affected() const;

 private:
  struct Clear {
    void operator()(pg_result* r) const;
  };
  std::unique_ptr<pg_result, Clear> r_;
};

class PgConnection {
 public:
  // Connects with a libpq connection URI (postgresql://user@host:port/dbname?...). The
  // password, when one is needed, comes from where libpq looks (PGPASSWORD, ~/.pgpass) or
  // from `password`. Throws PostgresError with libpq's reason (a wrong password and a
  // missing database each say so), the URI shown without any password in it.
  // A statement that fails because the server went away (the connection broke, the server
  // shutting down or starting up) throws StoreUnavailable (storage/store.hpp) instead.
  explicit PgConnection(const std::string& uri, const std::string& password = "");
  PgConnection(const PgConnection&) = delete;
  PgConnection& operator=(const PgConnection&) = delete;

  // A statement of this SQL text ($1, $2, ... for its parameters), prepared at its first use
  // on this connection and kept, run with these parameters.
  PgResult prepared(std::string_view sql, const std::vector<PgParam>& params = {});
  // One or more statements with no parameters (migrations, BEGIN, COMMIT).
  PgResult execute(std::string_view sql);

  // A connection the server dropped (a restart, pg_terminate_backend) is connected again
  // here, its statements to be prepared afresh: true when it was reconnected. Throws
  // PostgresError when it cannot be.
  bool reconnect_if_broken();
  [[nodiscard]] bool broken() const;
  // How many statements have succeeded on this connection (a write compares it before and
  // after: none, and nothing of the write reached the server).
  [[nodiscard]] std::uint64_t succeeded() const { return succeeded_; }

  // For a connection that LISTENs: its socket (to wait on), reading what has arrived (false
  // when the connection broke), and the payloads of the notifications read, in order.
  [[nodiscard]] int socket() const;
  bool consume_input();
  std::vector<std::string> notifications();

 private:
  PgResult check(pg_result* r, std::string_view sql) const;
  struct Finish {
    void operator()(pg_conn* c) const;
  };
  std::unique_ptr<pg_conn, Finish> conn_;
  std::string uri_;
  std::unordered_map<std::string, std::string> statements_;  // SQL text -> its prepared name
  mutable std::uint64_t succeeded_ = 0;
};

// BEGIN ... COMMIT; rolls back unless committed.
class PgTransaction {
 public:
  explicit PgTransaction(PgConnection& c);
  ~PgTransaction();  // never throws
  PgTransaction(const PgTransaction&) = delete;
  PgTransaction& operator=(const PgTransaction&) = delete;
  void commit();

 private:
  PgConnection& c_;
  bool done_ = false;
};

// Whether a store location names a PostgreSQL database: postgresql:// or postgres://.
[[nodiscard]] bool is_postgres_uri(std::string_view location);
// The URI with any password in it replaced by "***", for messages and logs.
[[nodiscard]] std::string redacted_uri(std::string_view uri);
// Whether the URI gives a password, however it is spelt (libpq's own parse: %-encoded keys too).
[[nodiscard]] bool uri_has_password(const std::string& uri);

}  // namespace sanrl::storage
