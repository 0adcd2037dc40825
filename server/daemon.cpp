#include "server/daemon.hpp"

#include <fcntl.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>
#include <thread>

#include <boost/program_options.hpp>

#include "api/agent_host.hpp"
#include "api/metrics.hpp"
#include "common/flags.hpp"
#include "common/usage_error.hpp"
#include "common/version.hpp"
#include "robot_bridge/robot_kind.hpp"
#include "server/listener.hpp"
#include "server/log.hpp"
#include "server/shared_state.hpp"
#include "server/stream_relay.hpp"
#include "server/web_assets.hpp"
#include "storage/postgres.hpp"
#include "storage/store.hpp"

namespace sanrl::server {
namespace po = boost::program_options;

namespace {

struct Config {
  std::string listen = "127.0.0.1:8080";
  std::string db = "sanrl.db";
  std::string token_file;
  long long threads = 2;  // read signed: program_options reads "-4294967295" into an unsigned as 1
  long long max_policies = 256;
  std::string log_level = "info";
  std::string config_file;
  std::string web_dir;
  double request_timeout = 10;
  double stream_timeout = 10;
  std::string synchronous = "normal";
  std::string db_password_file;
  std::string replica, advertise;
  double lease = 10;
};

// The runs' worker pool, never the network threads.
class WorkerPool final : public api::Executor {
 public:
  explicit WorkerPool(unsigned threads) : pool_(threads) {}
  void post(std::function<void()> job) override { net::post(pool_, std::move(job)); }
  void join() { pool_.join(); }

 private:
  net::thread_pool pool_;
};

// One daemon per database: a second one would mark the first one's runs interrupted and
// collide with its episodes. An flock on DB.lock, which the kernel releases however the
// holder ends (even kill -9). Other readers of the database file itself are not affected.
// On PostgreSQL several daemons (replicas) share the database: runs are leased
// (storage/postgres_store.cpp, docs/cluster.md).
class DatabaseLock {
 public:
  explicit DatabaseLock(const std::string& db) {
    if (storage::is_postgres_uri(db)) return;  // replicas share it
    if (db == ":memory:" || db.empty()) return;
    const std::string path = db + ".lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw UsageError("--db: cannot create " + path + ": " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int why = errno;
      ::close(fd_);
      if (why == EWOULDBLOCK) throw UsageError("--db: " + db + " is in use by another sanrld (it holds " + path + ")");
      throw UsageError("--db: cannot lock " + path + ": " + std::strerror(why));
    }
  }
  ~DatabaseLock() {
    if (fd_ >= 0) ::close(fd_);
  }
  DatabaseLock(const DatabaseLock&) = delete;
  DatabaseLock& operator=(const DatabaseLock&) = delete;

 private:
  int fd_ = -1;
};

tcp::endpoint parse_listen(const std::string& text) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos) throw UsageError("--listen: expected ADDR:PORT, got \"" + text + "\"");
  std::string host = text.substr(0, colon);
  const std::string port_text = text.substr(colon + 1);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  if (host == "localhost") host = "127.0.0.1";
  unsigned long port = 0;
  try {
    std::size_t used = 0;
    port = std::stoul(port_text, &used);
    if (used != port_text.size() || port > 65535) throw std::invalid_argument("port");
  } catch (const std::exception&) {
    throw UsageError("--listen: invalid port \"" + port_text + "\" (0 to 65535; 0 picks a free port)");
  }
  beast::error_code ec;
  const auto address = net::ip::make_address(host, ec);
  if (ec) throw UsageError("--listen: invalid address \"" + host + "\"");
  return {address, static_cast<unsigned short>(port)};
}

// A secret kept in a file (its surrounding white space dropped), named by a flag.
std::string read_secret(const std::string& path, const std::string& flag) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw UsageError(flag + ": \"" + path + "\" is a directory, not a file");
  std::ifstream in(path);
  if (!in) throw UsageError(flag + ": cannot read \"" + path + "\"");
  std::stringstream s;
  s << in.rdbuf();
  std::string token = s.str();
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back()))) token.pop_back();
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.front()))) token.erase(token.begin());
  if (token.empty()) throw UsageError(flag + ": \"" + path + "\" is empty");
  return token;
}

constexpr const char* k_usage =
    "Usage: sanrld [--listen ADDR:PORT] [--db PATH|URI] [--token-file PATH] [--threads N] [--log-level LEVEL] "
    "[--config FILE]\n\n"
    "Hosts SAN-RL agents behind a REST and WebSocket API (see api/openapi.yaml). With no flags it serves\n"
    "127.0.0.1:8080 from ./sanrl.db, with the built-in networks `navigation`, `navigation-continuous`, `office` and `jobs`,\n"
    "maps `paper`, `fig6`, `ambush` and `lookout`, and symbolic worlds `office` and `jobs`;\n"
    "the dashboard is at http://127.0.0.1:8080/.\n";

}  // namespace

int run_daemon(const std::vector<std::string>& args) {
  Config c;
  po::options_description desc("Options");
  desc.add_options()("help,h", "print this help")("version", "print the version")(
      "listen", po::value(&c.listen)->default_value(c.listen), "address and port; port 0 picks a free one")(
      "db", po::value(&c.db)->default_value(c.db),
      "SQLite database file (created if missing; :memory: keeps nothing), or a PostgreSQL database: "
      "postgresql://USER@HOST:PORT/DBNAME")(
      "db-password-file", po::value(&c.db_password_file),
      "file holding the PostgreSQL password (else PGPASSWORD or ~/.pgpass; never in --db, which ps shows)")(
      "replica", po::value(&c.replica),
      "PostgreSQL only: this daemon's name among the replicas sharing the database, in run leases (default "
      "HOSTNAME-PID)")(
      "advertise", po::value(&c.advertise),
      "PostgreSQL only: the URL the other replicas reach this one at, http://HOST:PORT (default from --listen; "
      "the host name when listening on every address)")(
      "lease", po::value(&c.lease)->default_value(c.lease),
      "PostgreSQL only: seconds a run's lease lasts without a heartbeat; a killed replica's runs resume elsewhere "
      "after it")(
      "token-file", po::value(&c.token_file), "file holding the bearer token that state-changing requests need")(
      "threads", po::value(&c.threads)->default_value(c.threads),
      "network threads, worker threads for runs, and threads that work out policies")(
      "max-policies", po::value(&c.max_policies)->default_value(c.max_policies),
      "GET /policy requests taken at once (worked out or waiting); beyond, 503 with Retry-After")(
      "log-level", po::value(&c.log_level)->default_value(c.log_level), "debug | info | warn | error")(
      "request-timeout", po::value(&c.request_timeout)->default_value(c.request_timeout),
      "seconds a request may take to arrive before the connection is closed")(
      "stream-timeout", po::value(&c.stream_timeout)->default_value(c.stream_timeout),
      "seconds a stream client may leave a run, priorities or link frame unread (or take no data) before it is "
      "closed")(
      "synchronous", po::value(&c.synchronous)->default_value(c.synchronous),
      "normal: a commit survives sanrld being killed, not a power cut; full: a power cut too (an fsync per "
      "commit)")(
      "web-dir", po::value(&c.web_dir),
      "serve the dashboard from this directory (read on every request) instead of the built-in one")(
      "config", po::value(&c.config_file), "a config file of `key = value` lines with the same keys");
  try {
    po::variables_map vm;
    po::store(parse_flags(args, desc), vm);
    if (vm.count("help")) {
      std::cout << k_usage << "\n" << desc;
      return 0;
    }
    if (vm.count("version")) {
      std::cout << "sanrld " << k_version << "\n";
      return 0;
    }
    if (vm.count("config")) {
      std::ifstream file(vm["config"].as<std::string>());
      if (!file) throw UsageError("--config: cannot read \"" + vm["config"].as<std::string>() + "\"");
      po::options_description file_options;
      file_options.add(desc);
      po::store(po::parse_config_file(file, file_options), vm);  // flags given on the line win
    }
    po::notify(vm);
    LogLevel level = LogLevel::info;
    if (!parse_log_level(c.log_level, level)) throw UsageError("--log-level: expected debug, info, warn or error");
    set_log_level(level);
    if (!(c.request_timeout >= 0.1 && c.request_timeout <= 3600))
      throw UsageError("--request-timeout: must be between 0.1 and 3600 seconds");
    if (!(c.stream_timeout >= 0.1 && c.stream_timeout <= 3600))
      throw UsageError("--stream-timeout: must be between 0.1 and 3600 seconds");
    if (c.threads < 1 || c.threads > 256) throw UsageError("--threads: must be between 1 and 256");
    if (c.max_policies < 1 || c.max_policies > 65536) throw UsageError("--max-policies: must be between 1 and 65536");
    if (c.synchronous != "normal" && c.synchronous != "full") throw UsageError("--synchronous: expected normal or full");
    const auto endpoint = parse_listen(c.listen);
    // An empty --db (an unset variable) would be SQLite's throw-away database: refused.
    if (c.db.empty()) throw UsageError("--db: empty path (a file, :memory:, or postgresql://...)");
    std::optional<std::string> token;
    if (!c.token_file.empty()) token = read_secret(c.token_file, "--token-file");
    std::string db_password;
    if (storage::is_postgres_uri(c.db)) {
      if (storage::redacted_uri(c.db) != c.db || storage::uri_has_password(c.db))
        throw UsageError("--db: the URI holds a password, which ps shows to every user; use --db-password-file, "
                         "PGPASSWORD or ~/.pgpass");
      if (!c.db_password_file.empty()) db_password = read_secret(c.db_password_file, "--db-password-file");
    } else {
      for (const auto& [flag, given] : {std::pair{"--db-password-file", !c.db_password_file.empty()},
                                        std::pair{"--replica", !c.replica.empty()},
                                        std::pair{"--advertise", !c.advertise.empty()},
                                        std::pair{"--lease", !vm["lease"].defaulted()}})
        if (given) throw UsageError(std::string(flag) + ": only for a PostgreSQL --db (postgresql://...)");
    }
    if (!(c.lease >= 0.5 && c.lease <= 3600)) throw UsageError("--lease: must be between 0.5 and 3600 seconds");
    if (c.replica.size() > 200 ||
        std::any_of(c.replica.begin(), c.replica.end(), [](unsigned char ch) { return ch < 0x20 || ch == 0x7F; }))
      throw UsageError("--replica: at most 200 characters, none of them control characters");
    if (!c.advertise.empty()) {
      const std::string given = c.advertise;
      const auto bad = [&] { return UsageError("--advertise: expected http://HOST:PORT, got \"" + given + "\""); };
      if (!c.advertise.starts_with("http://")) throw bad();
      while (c.advertise.size() > 7 && c.advertise.back() == '/') c.advertise.pop_back();
      const std::string_view rest = std::string_view(c.advertise).substr(7);
      // HOST is a name, an IPv4 address or a bracketed IPv6 one; PORT, if given, 1 to 65535.
      std::size_t host_end = rest.starts_with('[') ? rest.find(']') : rest.find(':');
      if (rest.starts_with('[')) host_end = host_end == std::string_view::npos ? host_end : host_end + 1;
      const auto host = rest.substr(0, std::min(host_end, rest.size()));
      if (host.empty() || host == "[]" || host.find_first_of("/?#@ ") != std::string_view::npos) throw bad();
      if (host_end != std::string_view::npos && host_end < rest.size()) {
        if (rest[host_end] != ':') throw bad();
        const auto port = rest.substr(host_end + 1);
        unsigned long value = 0;
        const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), value);
        if (port.empty() || ec != std::errc() || end != port.data() + port.size() || value < 1 || value > 65535)
          throw bad();
      }
    }
    api::WebFiles web = embedded_web_files();
    if (!c.web_dir.empty()) {
      try {
        web = directory_web_files(c.web_dir);
      } catch (const std::runtime_error& e) {
        throw UsageError(e.what());
      }
    }

    // "stopped" is logged last, once the database and its lock are let go: a script that
    // starts the next daemon on that line finds the database free.
    struct StoppedLog {
      bool clean = false;
      ~StoppedLog() {
        if (clean) log_info("stopped");
      }
    } stopped_log;
    const DatabaseLock db_lock(c.db);
    std::unique_ptr<storage::Store> store;
    try {
      store = storage::open_store(c.db, c.synchronous == "full" ? storage::Durability::full : storage::Durability::normal,
                                  db_password, storage::ClusterOptions{c.replica, c.lease});
    } catch (const storage::PostgresError& e) {
      throw UsageError(std::string("--db: ") + e.what());
    } catch (const storage::StoreUnavailable& e) {
      throw UsageError(std::string("--db: ") + e.what());
    } catch (const std::runtime_error& e) {  // SQLite: not a database, a directory, no permission
      throw UsageError(std::string("--db: ") + e.what());
    }
    if (c.db == ":memory:") log_warn("--db :memory: keeps nothing: every agent and episode is gone when sanrld stops");
    api::Metrics metrics;
    const auto threads_n = static_cast<unsigned>(c.threads);
    WorkerPool workers(threads_n);
    StreamLimits stream_limits;
    stream_limits.timeout = std::chrono::duration_cast<StreamClock::duration>(std::chrono::duration<double>(c.stream_timeout));
    auto streams = std::make_shared<shared_state>(stream_limits);
    // The kinds of world agents may name: the built-in ones and a robot over rosbridge.
    api::WorldKinds worlds;
    worlds.add(robot_bridge::robot_world_kind());
    net::io_context ioc{static_cast<int>(c.threads)};
    // Among replicas, the streams of runs on other replicas come through this (before the
    // host: the host's heartbeat uses it until the host ends).
    WebSocketRelay relay(ioc, streams);
    api::AgentHost host(*store, workers, *streams, metrics, worlds);
    host.set_split_options({.workers = threads_n});  // a test run splits over at most the pool's workers
    host.set_logger([](std::string_view severity, const std::string& line) {
      log(severity == "warn" ? LogLevel::warn : severity == "error" ? LogLevel::error : severity == "debug" ? LogLevel::debug
                                                                                                     : LogLevel::info,
          line);
    });
    ComputePool compute(threads_n, static_cast<int>(c.max_policies));
    ServerContext context{host, metrics, api::RouterOptions{token, k_version, std::move(web)}, streams,
                          std::chrono::milliseconds(static_cast<long>(c.request_timeout * 1000)), &compute};
    // Bound before the agents are loaded (it accepts once they are): the port is known, and
    // among replicas the URL the others reach this one at.
    std::shared_ptr<listener> server;
    try {
      server = std::make_shared<listener>(ioc, endpoint, context);
    } catch (const boost::system::system_error& e) {  // in use, or an address not on this host
      throw UsageError("--listen: cannot listen on " + c.listen + ": " + e.code().message());
    }
    const auto bound = server->local_endpoint();
    if (auto* cluster = store->cluster()) {
      if (c.advertise.empty()) {
        std::string host_name = bound.address().to_string();
        if (bound.address().is_unspecified()) {
          char name[256] = {};
          host_name = ::gethostname(name, sizeof name - 1) == 0 ? std::string(name) : "localhost";
        } else if (bound.address().is_v6()) {
          host_name = "[" + host_name + "]";
        }
        c.advertise = std::string("http://").append(host_name).append(":").append(std::to_string(bound.port()));
      }
      host.set_cluster_url(c.advertise);
      host.set_stream_relay(&relay);
      std::ostringstream lease;
      lease << cluster->lease_seconds();
      log_info("replica " + cluster->replica() + " of the database, reached at " + c.advertise + " (lease " +
               lease.str() + " s)");
    }
    try {
      host.start();
    } catch (const storage::PostgresError& e) {
      throw UsageError(e.what());
    } catch (const storage::StoreUnavailable& e) {
      throw UsageError(std::string("--db: ") + e.what());
    }
    log_info("sanrld " + std::string(k_version) + " listening on " + bound.address().to_string() + ":" +
             std::to_string(bound.port()) + " (database " + storage::redacted_uri(c.db) +
             (token ? ", token required for changes" : "") + ")");
    log_info("dashboard at http://" + (bound.address().is_v6() ? "[" + bound.address().to_string() + "]"
                                                                 : bound.address().to_string()) +
             ":" + std::to_string(bound.port()) + "/" + (c.web_dir.empty() ? "" : " (from " + c.web_dir + ")"));
    server->run();

    // glibc keeps in its arenas what is freed after a burst (frames queued for slow stream
    // clients, a large page of episodes) and gives it back to the system only when asked. Asked
    // every 10 s, the daemon's RSS follows what it uses, which is what a memory limit and a
    // soak watch; a trim of a heap this size takes well under a millisecond.
    net::steady_timer trim(ioc);
    std::function<void()> schedule_trim = [&] {
      trim.expires_after(std::chrono::seconds(10));
      trim.async_wait([&](beast::error_code ec) {
        if (ec) return;
#if defined(__GLIBC__)
        ::malloc_trim(0);
#endif
        schedule_trim();
      });
    };
    schedule_trim();

    net::signal_set signals(ioc, SIGINT, SIGTERM);
    std::thread stopper;
    signals.async_wait([&](beast::error_code ec, int signal) {
      if (ec) return;
      log_info(std::string("received ") + (signal == SIGINT ? "SIGINT" : "SIGTERM") + ": shutting down");
      server->stop();
      // Runs stop at an episode boundary (the running episode is discarded), streams close,
      // then the network threads end.
      stopper = std::thread([&] {
        host.shutdown();
        relay.close_all();
        // Each stream client gets what it is owed (its run's last frame) and a close frame,
        // for at most 3 s; then the network threads end.
        streams->close_all();
        // So do the requests being worked out on the compute pool: a 503 each.
        for (int i = 0; i < 300 && (streams->clients() > 0 || compute.taken() > 0); ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
        ioc.stop();
      });
    });

    std::vector<std::thread> threads;
    for (unsigned i = 1; i < threads_n; ++i) threads.emplace_back([&] { ioc.run(); });
    ioc.run();
    for (auto& t : threads) t.join();
    if (stopper.joinable()) stopper.join();
    workers.join();
    compute.join();  // each one taken sees the host stopping and answers 503 between two states
    stopped_log.clean = true;
    return 0;
  } catch (const UsageError& e) {
    std::cerr << "sanrld: " << e.what() << "\n";
    return 2;
  } catch (const po::error& e) {
    std::cerr << "sanrld: " << e.what() << " (see 'sanrld --help')\n";
    return 2;
  } catch (const std::exception& e) {
    log_error(e.what());
    return 1;
  }
}

}  // namespace sanrl::server
