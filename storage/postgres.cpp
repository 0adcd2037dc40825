#include "storage/postgres.hpp"

#include <libpq-fe.h>

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <system_error>

#include "storage/store.hpp"

namespace sanrl::storage {
namespace {

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

PgParam::PgParam(std::int64_t value) : text_(std::to_string(value)) {}

PgParam::PgParam(double value) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, value);  // shortest exact
  text_ = std::string(buf, ec == std::errc() ? end : buf);
}

void PgResult::Clear::operator()(pg_result* r) const { PQclear(r); }
int PgResult::rows() const { return PQntuples(r_.get()); }
bool PgResult::is_null(int row, int column) const { return PQgetisnull(r_.get(), row, column) != 0; }
std::string PgResult::text(int row, int column) const {
  return {PQgetvalue(r_.get(), row, column), static_cast<std::size_t>(PQgetlength(r_.get(), row, column))};
}
std::int64_t PgResult::int64(int row, int column) const {
  const char* v = PQgetvalue(r_.get(), row, column);
  std::int64_t out = 0;
  std::from_chars(v, v + PQgetlength(r_.get(), row, column), out);
  return out;
}
double PgResult::real(int row, int column) const {
  const char* v = PQgetvalue(r_.get(), row, column);
  double out = 0;
  std::from_chars(v, v + PQgetlength(r_.get(), row, column), out);
  return out;
}
std::int64_t PgResult::affected() const {
  const char* n = PQcmdTuples(r_.get());
  return *n ? std::strtoll(n, nullptr, 10) : 0;
}

void PgConnection::Finish::operator()(pg_conn* c) const { PQfinish(c); }

PgConnection::PgConnection(const std::string& uri, const std::string& password) {
  // expand_dbname: the first "dbname" is the whole URI; a password given here wins over one in it.
  // connect_timeout before the URI, so that one given in it wins: a server that does not answer
  // is given up on, not waited for as long as TCP would.
  const char* keys[] = {"connect_timeout", "dbname", password.empty() ? nullptr : "password", nullptr};
  const char* values[] = {"10", uri.c_str(), password.empty() ? nullptr : password.c_str(), nullptr};
  uri_ = redacted_uri(uri);
  conn_.reset(PQconnectdbParams(keys, values, /*expand_dbname=*/1));
  if (!conn_) throw PostgresError("", "PostgreSQL at " + redacted_uri(uri) + ": out of memory");
  if (PQstatus(conn_.get()) != CONNECTION_OK)
    throw PostgresError("", "PostgreSQL at " + redacted_uri(uri) + ": " + trimmed(PQerrorMessage(conn_.get())));
  // Notices (an IF NOT EXISTS that found the table) are not the daemon's log.
  PQsetNoticeProcessor(conn_.get(), [](void*, const char*) {}, nullptr);
}

PgResult PgConnection::check(pg_result* r, std::string_view sql) const {
  PgResult result(r);
  const auto status = PQresultStatus(r);
  if (status == PGRES_COMMAND_OK || status == PGRES_TUPLES_OK) {
    ++succeeded_;
    return result;
  }
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  std::string what = r ? PQresultErrorMessage(r) : "";
  if (what.empty()) what = PQerrorMessage(conn_.get());
  const std::string code = state ? state : "";
  // The server gone (a restart, a shutdown, the network): 08 connection exceptions, 57P01-03
  // (shut down by an administrator or a crash, or starting up).
  if (PQstatus(conn_.get()) != CONNECTION_OK || code.starts_with("08") || code == "57P01" || code == "57P02" ||
      code == "57P03")
    throw StoreUnavailable("PostgreSQL at " + uri_ + " is unreachable: " + trimmed(what));
  throw PostgresError(code, "PostgreSQL: " + trimmed(what) + " (in: " + std::string(sql.substr(0, 80)) + ")");
}

PgResult PgConnection::prepared(std::string_view sql, const std::vector<PgParam>& params) {
  auto it = statements_.find(std::string(sql));
  if (it == statements_.end()) {
    const std::string name = std::string("s").append(std::to_string(statements_.size() + 1));  // GCC 12: no "s" + s
    check(PQprepare(conn_.get(), name.c_str(), std::string(sql).c_str(), 0, nullptr), sql);
    it = statements_.emplace(std::string(sql), name).first;
  }
  std::vector<const char*> values;
  values.reserve(params.size());
  for (const auto& p : params) values.push_back(p.c_str());
  return check(PQexecPrepared(conn_.get(), it->second.c_str(), static_cast<int>(values.size()), values.data(), nullptr,
                              nullptr, 0),
               sql);
}

PgResult PgConnection::execute(std::string_view sql) { return check(PQexec(conn_.get(), std::string(sql).c_str()), sql); }

bool PgConnection::reconnect_if_broken() {
  if (PQstatus(conn_.get()) == CONNECTION_OK) return false;
  PQreset(conn_.get());  // the same parameters, password included
  if (PQstatus(conn_.get()) != CONNECTION_OK)
    throw StoreUnavailable("PostgreSQL at " + uri_ + " is unreachable (the connection was lost and reconnecting failed: " +
                           trimmed(PQerrorMessage(conn_.get())) + ")");
  statements_.clear();  // the new session has none of them
  return true;
}

bool PgConnection::broken() const { return PQstatus(conn_.get()) != CONNECTION_OK; }
int PgConnection::socket() const { return PQsocket(conn_.get()); }
bool PgConnection::consume_input() { return PQconsumeInput(conn_.get()) == 1 && !broken(); }

std::vector<std::string> PgConnection::notifications() {
  std::vector<std::string> out;
  while (PGnotify* n = PQnotifies(conn_.get())) {
    out.emplace_back(n->extra);
    PQfreemem(n);
  }
  return out;
}

PgTransaction::PgTransaction(PgConnection& c) : c_(c) { c_.execute("BEGIN"); }
PgTransaction::~PgTransaction() {
  if (done_) return;
  try {
    c_.execute("ROLLBACK");
  } catch (...) {  // the connection is gone: the server has rolled it back itself
  }
}
void PgTransaction::commit() {
  c_.execute("COMMIT");
  done_ = true;
}

bool uri_has_password(const std::string& uri) {
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(uri.c_str(), &error);
  if (error) PQfreemem(error);
  if (!options) return false;  // not parsable: the connection will say why
  bool found = false;
  for (auto* o = options; o->keyword; ++o)
    if (std::string_view(o->keyword) == "password" && o->val && *o->val) found = true;
  PQconninfoFree(options);
  return found;
}

bool is_postgres_uri(std::string_view location) {
  return location.starts_with("postgresql://") || location.starts_with("postgres://");
}

std::string redacted_uri(std::string_view uri) {
  // Built by appending (GCC 12 warns falsely of std::string::replace here).
  std::string out;
  out.reserve(uri.size());
  std::size_t from = 0;
  const auto mask = [&](std::size_t begin, std::size_t end) {  // uri[begin, end) becomes ***
    out.append(uri.substr(from, begin - from)).append("***");
    from = end;
  };
  // user:password@ in the authority.
  const auto scheme = uri.find("://");
  if (scheme != std::string_view::npos) {
    const auto start = scheme + 3;
    const auto end = std::min(uri.find_first_of("/?", start), uri.size());
    const auto at = uri.substr(start, end - start).rfind('@');
    if (at != std::string_view::npos) {
      const auto colon = uri.substr(start, at).find(':');
      if (colon != std::string_view::npos) mask(start + colon + 1, start + at);
    }
  }
  // password=... among the query parameters.
  for (auto p = uri.find("password=", from); p != std::string_view::npos; p = uri.find("password=", p + 1)) {
    if (p == 0 || (uri[p - 1] != '?' && uri[p - 1] != '&')) continue;
    const auto value = p + 9;
    mask(value, std::min(uri.find('&', value), uri.size()));
  }
  out.append(uri.substr(from));
  return out;
}

}  // namespace sanrl::storage
