#pragma once
// The stream channels of every agent (the chat-multi `shared_state`, one channel per agent):
// frames are serialized once by the host and appended to the agent's channel, from which
// each client pulls what its subscription asks for.
#include <cstdint>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "api/stream.hpp"
#include "server/stream_channel.hpp"

namespace sanrl::server {

class shared_state final : public api::FrameSink {
 public:
  explicit shared_state(StreamLimits limits = {}) : limits_(limits) {}

  [[nodiscard]] const StreamLimits& limits() const { return limits_; }

  // The agent's channel, created on its first client; the client leaves it when it ends.
  std::pair<std::shared_ptr<StreamChannel>, StreamChannel::Id> join(std::int64_t agent,
                                                                    const api::Subscription& subscription,
                                                                    const std::shared_ptr<StreamSubscriber>& client);
  void leave(std::int64_t agent, StreamChannel::Id id);

  [[nodiscard]] bool has_subscribers(std::int64_t agent) const override;
  [[nodiscard]] double wanted_rate(std::int64_t agent, api::FrameKind kind) const override;
  void publish(std::int64_t agent, api::Frame frame) override;
  void end(std::int64_t agent, const std::string& reason) override;
  // Closes every stream (daemon shutdown): each client is sent what it is owed, then 1001;
  // so is every client that joins afterwards.
  void close_all();
  // The stream clients still connected.
  [[nodiscard]] std::size_t clients() const;

 private:
  [[nodiscard]] std::shared_ptr<StreamChannel> channel(std::int64_t agent) const;

  const StreamLimits limits_;
  mutable std::mutex mutex_;
  std::unordered_map<std::int64_t, std::shared_ptr<StreamChannel>> channels_;
  std::vector<std::weak_ptr<StreamSubscriber>> clients_;  // for close_all; expired ones pruned on join
  bool closed_ = false;  // close_all() was called: a client joining later is closed at once
};

}  // namespace sanrl::server
