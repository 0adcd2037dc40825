#pragma once
// A thin RAII layer over SQLite (the SQLiteCpp shape): a connection, prepared statements
// that are reset and reused, and a transaction that rolls back unless committed.
//
// Thread safety: a Database and its statements belong to one thread at a time; the
// storage layer above serializes access with a mutex.
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>

struct sqlite3;
struct sqlite3_stmt;

namespace sanrl::storage {

class SqliteError : public std::runtime_error {
 public:
  SqliteError(int code, const std::string& what) : std::runtime_error(what), code_(code) {}
  [[nodiscard]] int code() const { return code_; }

 private:
  int code_;
};

class Database;

class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  Statement(Statement&&) noexcept = default;
  Statement& operator=(Statement&&) noexcept = default;
  ~Statement() = default;

  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view value);
  Statement& bind_null(int index);

  // Steps once: true while a row is available.
  bool step();
  // Steps to completion (an INSERT, UPDATE or DELETE), then resets.
  void run();
  // Resets for reuse and clears the bindings.
  void reset();

  [[nodiscard]] std::int64_t column_int(int index) const;
  [[nodiscard]] double column_double(int index) const;
  [[nodiscard]] std::string column_text(int index) const;
  [[nodiscard]] bool column_is_null(int index) const;

 private:
  struct Finalizer {
    void operator()(sqlite3_stmt* s) const;
  };
  Database* db_;
  std::unique_ptr<sqlite3_stmt, Finalizer> stmt_;
};

class Database {
 public:
  // Opens (creating) the file; ":memory:" for tests.
  explicit Database(const std::string& path);
  // Its cached statements point back at it: it stays where it was made.
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  // A statement of this SQL text, prepared at its first use and kept for the connection's
  // life (SQLITE_PREPARE_PERSISTENT), so a hot query is parsed and planned once. The lease
  // resets it (bindings too) when it goes, even on an exception. One lease of a text at a time.
  class Lease {
   public:
    explicit Lease(Statement& s) : s_(&s) {}
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    ~Lease() { s_->reset(); }
    Statement& operator*() const { return *s_; }
    Statement* operator->() const { return s_; }

   private:
    Statement* s_;
  };
  [[nodiscard]] Lease prepared(std::string_view sql);

  void execute(std::string_view sql);  // one or more statements, no results
  [[nodiscard]] std::int64_t last_insert_rowid() const;
  [[nodiscard]] int changes() const;
  [[nodiscard]] sqlite3* handle() const { return db_.get(); }
  [[noreturn]] void fail(int code, std::string_view what) const;

 private:
  struct Closer {
    void operator()(sqlite3* db) const;
  };
  std::unique_ptr<sqlite3, Closer> db_;
  // After db_: finalized before the connection closes.
  std::unordered_map<std::string, std::unique_ptr<Statement>> statements_;
};

// BEGIN IMMEDIATE: takes the write lock up front, so a writer never deadlocks upgrading.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();  // rolls back if not committed; never throws
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace sanrl::storage
