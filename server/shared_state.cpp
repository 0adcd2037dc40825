#include "server/shared_state.hpp"

#include <algorithm>

#include "server/websocket_session.hpp"

namespace sanrl::server {

void shared_state::join(std::int64_t agent, const std::shared_ptr<websocket_session>& session) {
  std::lock_guard lock(mutex_);
  sessions_[agent].push_back(session);
}

void shared_state::leave(std::int64_t agent, const websocket_session* session) {
  std::lock_guard lock(mutex_);
  auto it = sessions_.find(agent);
  if (it == sessions_.end()) return;
  auto& list = it->second;
  list.erase(std::remove_if(list.begin(), list.end(),
                            [&](const std::weak_ptr<websocket_session>& w) {
                              auto s = w.lock();
                              return !s || s.get() == session;
                            }),
             list.end());
  if (list.empty()) sessions_.erase(it);
}

bool shared_state::has_subscribers(std::int64_t agent) const {
  std::lock_guard lock(mutex_);
  return sessions_.count(agent) != 0;
}

void shared_state::publish(std::int64_t agent, api::FrameKind kind, std::shared_ptr<const std::string> frame) {
  std::vector<std::weak_ptr<websocket_session>> targets;
  {
    std::lock_guard lock(mutex_);
    auto it = sessions_.find(agent);
    if (it == sessions_.end()) return;
    targets = it->second;
  }
  // Sent after the lock is released, each onto its session's strand.
  for (auto& w : targets)
    if (auto s = w.lock()) s->send(kind, frame);
}

void shared_state::close_all() {
  std::vector<std::weak_ptr<websocket_session>> all;
  {
    std::lock_guard lock(mutex_);
    for (auto& [agent, list] : sessions_) all.insert(all.end(), list.begin(), list.end());
  }
  for (auto& w : all)
    if (auto s = w.lock()) s->close();
}

}  // namespace sanrl::server
