#pragma once
// The stream subscribers of every agent (the chat-multi `shared_state`): frames are
// serialized once by the host and posted to each subscriber's strand.
#include <cstdint>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "api/agent_host.hpp"

namespace sanrl::server {

class websocket_session;

class shared_state final : public api::FrameSink {
 public:
  void join(std::int64_t agent, const std::shared_ptr<websocket_session>& session);
  void leave(std::int64_t agent, const websocket_session* session);

  bool has_subscribers(std::int64_t agent) const override;
  void publish(std::int64_t agent, api::FrameKind kind, std::shared_ptr<const std::string> frame) override;
  // Closes every stream (daemon shutdown).
  void close_all();

 private:
  mutable std::mutex mutex_;
  std::unordered_map<std::int64_t, std::vector<std::weak_ptr<websocket_session>>> sessions_;
};

}  // namespace sanrl::server
