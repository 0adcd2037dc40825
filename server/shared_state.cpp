#include "server/shared_state.hpp"

#include <algorithm>

namespace sanrl::server {

std::pair<std::shared_ptr<StreamChannel>, StreamChannel::Id> shared_state::join(
    std::int64_t agent, const api::Subscription& subscription, const std::shared_ptr<StreamSubscriber>& client) {
  std::pair<std::shared_ptr<StreamChannel>, StreamChannel::Id> joined;
  bool closed = false;
  {
    std::lock_guard lock(mutex_);  // held while joining, so that leave() cannot drop the channel meanwhile
    auto& slot = channels_[agent];
    if (!slot) slot = std::make_shared<StreamChannel>(agent, limits_);
    std::erase_if(clients_, [](const std::weak_ptr<StreamSubscriber>& w) { return w.expired(); });
    clients_.push_back(client);
    joined = {slot, slot->join(subscription, client)};
    closed = closed_;
  }
  // A client whose upgrade finished after close_all() is closed too (after the lock, as close_all does).
  if (closed) client->close();
  return joined;
}

void shared_state::leave(std::int64_t agent, StreamChannel::Id id) {
  // Declared before the lock: the channel, if this was its last client, dies after it.
  std::shared_ptr<StreamChannel> c = channel(agent);
  if (!c || !c->leave(id)) return;
  std::lock_guard lock(mutex_);
  auto it = channels_.find(agent);
  // Another client may have joined in between; the channel stays for it.
  if (it != channels_.end() && it->second == c && c->empty()) {
    channels_.erase(it);
  }
}

std::shared_ptr<StreamChannel> shared_state::channel(std::int64_t agent) const {
  std::lock_guard lock(mutex_);
  auto it = channels_.find(agent);
  return it == channels_.end() ? nullptr : it->second;
}

bool shared_state::has_subscribers(std::int64_t agent) const {
  std::lock_guard lock(mutex_);
  return channels_.count(agent) != 0;
}

double shared_state::wanted_rate(std::int64_t agent, api::FrameKind kind) const {
  auto c = channel(agent);
  return c ? c->wanted_rate(kind) : 0.0;
}

void shared_state::publish(std::int64_t agent, api::Frame frame) {
  if (auto c = channel(agent)) c->publish(std::move(frame), StreamClock::now());
}

void shared_state::end(std::int64_t agent, const std::string& reason) {
  if (auto c = channel(agent)) c->end(reason);
}

std::size_t shared_state::clients() const {
  std::lock_guard lock(mutex_);
  std::size_t n = 0;
  for (const auto& w : clients_) n += w.expired() ? 0U : 1U;
  return n;
}

void shared_state::close_all() {
  std::vector<std::shared_ptr<StreamSubscriber>> all;  // before the lock: they may be the last owners
  {
    std::lock_guard lock(mutex_);
    closed_ = true;
    for (auto& w : clients_)
      if (auto s = w.lock()) all.push_back(std::move(s));
  }
  for (auto& s : all) s->close();
}

}  // namespace sanrl::server
