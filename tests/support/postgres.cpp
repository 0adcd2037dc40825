#include "tests/support/postgres.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "storage/postgres.hpp"

namespace sanrl::test {
namespace {

std::string state_file() {
  const char* file = std::getenv("SANRL_TEST_POSTGRES_FILE");
  if (!file) throw std::runtime_error("SANRL_TEST_POSTGRES_FILE is not set: run the tests through ctest, which starts PostgreSQL");
  return file;
}

std::string first_line(const std::string& file) {
  std::ifstream in(file);
  std::string line;
  if (!std::getline(in, line) || line.empty())
    throw std::runtime_error("nothing in " + file + " (did tests/support/postgres.sh start fail?)");
  return line;
}

std::string admin_uri() { return first_line(state_file()); }

}  // namespace

TempPostgresDatabase::TempPostgresDatabase() : admin_(admin_uri()) {
  static std::atomic<int> count{0};
  name_ = "sanrl_test_" + std::to_string(::getpid()) + "_" + std::to_string(count++);
  storage::PgConnection(admin_).execute("CREATE DATABASE " + name_);
  uri_ = uri_of(name_);
}

TempPostgresDatabase::~TempPostgresDatabase() {
  try {
    storage::PgConnection(admin_).execute("DROP DATABASE IF EXISTS " + name_ + " WITH (FORCE)");
  } catch (...) {  // the server stops with the tests anyway
  }
}

std::string database_uri(const std::string& server_uri, const std::string& database) {
  std::string uri = server_uri;
  const auto at = uri.find("/postgres?");
  if (at == std::string::npos) throw std::runtime_error("not a postgres.sh server URI: " + server_uri);
  uri.replace(at, 10, "/" + database + "?");
  return uri;
}

std::string TempPostgresDatabase::uri_of(const std::string& database) const { return database_uri(admin_, database); }

std::string TempPostgresDatabase::own_by_password_role() const {
  storage::PgConnection(admin_).execute("ALTER DATABASE " + name_ + " OWNER TO sanrl_password");
  std::string uri = uri_;
  uri.replace(uri.find("user=sanrl"), 10, "user=sanrl_password");
  return uri;
}

void TempPostgresDatabase::drop_connections() const {
  storage::PgConnection(admin_).execute("SELECT pg_terminate_backend(pid, 10000) FROM pg_stat_activity WHERE datname = '" +
                                        name_ + "' AND pid <> pg_backend_pid()");
}

std::string TempPostgresDatabase::password() { return first_line(state_file() + ".password"); }

}  // namespace sanrl::test
