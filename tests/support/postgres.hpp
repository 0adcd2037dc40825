#pragma once
// A database of its own on the tests' PostgreSQL server (tests/support/postgres.sh, started by
// CTest before the tests that need it; the file SANRL_TEST_POSTGRES_FILE names holds its URI).
#include <string>

namespace sanrl::test {

// A server's URI (postgresql:///postgres?host=...&user=..., as postgres.sh writes it) for
// another database on it.
std::string database_uri(const std::string& server_uri, const std::string& database);

class TempPostgresDatabase {
 public:
  // Creates a fresh, empty database; throws with the reason when there is no server.
  TempPostgresDatabase();
  ~TempPostgresDatabase();  // drops it
  TempPostgresDatabase(const TempPostgresDatabase&) = delete;
  TempPostgresDatabase& operator=(const TempPostgresDatabase&) = delete;
  // postgresql:///NAME?host=...&user=...: what --db or open_store takes.
  [[nodiscard]] const std::string& uri() const { return uri_; }
  [[nodiscard]] const std::string& name() const { return name_; }
  // The same server's URI for another database.
  [[nodiscard]] std::string uri_of(const std::string& database) const;
  // This database handed to the server's role that logs in with a password (sanrl_password),
  // and its URI as that role; the password is password().
  [[nodiscard]] std::string own_by_password_role() const;
  [[nodiscard]] static std::string password();
  // Ends every session on this database but the caller's, as a server restart would, and waits
  // (up to 10 s each) until they have ended.
  void drop_connections() const;

 private:
  std::string admin_, name_, uri_;
};

}  // namespace sanrl::test
