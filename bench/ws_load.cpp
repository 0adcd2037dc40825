// Stream load: N WebSocket clients of one agent's stream for T seconds; prints frames
// received and the latency from a frame leaving the host (its wall_time) to its arrival.
//   sanrl_ws_load PORT AGENT CLIENTS SECONDS
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <nlohmann/json.hpp>

namespace net = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Client : std::enable_shared_from_this<Client> {
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buffer;
  std::vector<double>& latencies;
  std::size_t& frames;
  Client(net::io_context& ioc, std::vector<double>& l, std::size_t& f) : ws(ioc), latencies(l), frames(f) {}
  void read() {
    ws.async_read(buffer, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      const double arrived = now_seconds();
      auto j = nlohmann::json::parse(beast::buffers_to_string(self->buffer.data()), nullptr, false);
      self->buffer.consume(self->buffer.size());
      ++self->frames;
      if (j.is_object() && j.contains("wall_time")) self->latencies.push_back(arrived - j["wall_time"].get<double>());
      self->read();
    });
  }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s PORT AGENT CLIENTS SECONDS\n", argv[0]);
    return 2;
  }
  const auto port = static_cast<unsigned short>(std::stoi(argv[1]));
  const std::string target = std::string("/v1/agents/") + argv[2] + "/stream";
  const int clients = std::stoi(argv[3]);
  const double seconds = std::stod(argv[4]);
  net::io_context ioc;
  std::vector<double> latencies;
  std::size_t frames = 0;
  std::vector<std::shared_ptr<Client>> all;
  for (int i = 0; i < clients; ++i) {
    auto c = std::make_shared<Client>(ioc, latencies, frames);
    beast::get_lowest_layer(c->ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    c->ws.handshake("127.0.0.1", target);
    c->read();
    all.push_back(c);
  }
  ioc.run_for(std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::duration<double>(seconds)));
  std::sort(latencies.begin(), latencies.end());
  auto pct = [&](double p) {
    return latencies.empty() ? 0.0 : latencies[std::min(latencies.size() - 1, static_cast<std::size_t>(p * static_cast<double>(latencies.size())))];
  };
  std::printf("{\"clients\":%d,\"seconds\":%.1f,\"frames\":%zu,\"frames_per_s\":%.0f,\"latency_ms\":{\"p50\":%.3f,\"p99\":%.3f,\"max\":%.3f}}\n",
              clients, seconds, frames, static_cast<double>(frames) / seconds, 1000 * pct(0.5), 1000 * pct(0.99),
              latencies.empty() ? 0.0 : 1000 * latencies.back());
  return 0;
}
