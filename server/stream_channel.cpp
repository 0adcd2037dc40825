#include "server/stream_channel.hpp"

#include <algorithm>
#include <limits>

#include <nlohmann/json.hpp>

namespace sanrl::server {
namespace {

constexpr unsigned bit(api::FrameKind kind) { return 1U << static_cast<unsigned>(kind); }
constexpr unsigned k_essential = bit(api::FrameKind::priorities) | bit(api::FrameKind::run) | bit(api::FrameKind::link);

bool essential(api::FrameKind kind) { return (bit(kind) & k_essential) != 0; }

void tally(std::vector<std::pair<std::string, std::int64_t>>& counts, const std::string& key) {
  for (auto& [k, n] : counts)
    if (k == key) {
      ++n;
      return;
    }
  counts.emplace_back(key, 1);
}

}  // namespace

void EpisodeBatch::add(const api::EpisodeSummary& e, const std::shared_ptr<const std::string>& frame) {
  if (count == 0) {
    first = e.index;
    run_id = e.run_id;
    reward_min = reward_max = e.reward;
    component_names = e.component_names;
    component_sums.assign(e.components.size(), 0.0);
  }
  last = e.index;
  ++count;
  reward_sum += e.reward;
  reward_min = std::min(reward_min, e.reward);
  reward_max = std::max(reward_max, e.reward);
  for (std::size_t g = 0; g < e.components.size() && g < component_sums.size(); ++g) component_sums[g] += e.components[g];
  tally(outcomes, e.outcome);
  tally(modes, e.mode);
  wall_time = e.wall_time;
  last_episode = frame;
}

std::string EpisodeBatch::render(std::int64_t agent) const {
  using nlohmann::json;
  const double n = static_cast<double>(count);
  json components = json::object();
  for (std::size_t g = 0; g < component_sums.size(); ++g)
    components[component_names && g < component_names->size() ? (*component_names)[g] : std::to_string(g)] =
        component_sums[g] / n;
  json by_outcome = json::object(), by_mode = json::object();
  for (const auto& [k, v] : outcomes) by_outcome[k] = v;
  for (const auto& [k, v] : modes) by_mode[k] = v;
  const json frame = {{"type", "episodes"},
                      {"agent_id", agent},
                      {"wall_time", wall_time},
                      {"run_id", run_id},
                      {"first", first},
                      {"last", last},
                      {"count", count},
                      {"reward", {{"mean", reward_sum / n}, {"min", reward_min}, {"max", reward_max}}},
                      {"components", components},
                      {"outcomes", by_outcome},
                      {"modes", by_mode}};
  // The last episode's frame as it was serialized, spliced in rather than parsed again.
  std::string out = frame.dump();
  out.pop_back();
  out += ",\"last_episode\":";
  out += last_episode ? *last_episode : std::string("null");
  out += '}';
  return out;
}

StreamChannel::StreamChannel(std::int64_t agent, StreamLimits limits) : agent_(agent), limits_(limits) {}

StreamClock::duration StreamChannel::period(double hz) {
  return std::chrono::duration_cast<StreamClock::duration>(std::chrono::duration<double>(1.0 / hz));
}

StreamChannel::Id StreamChannel::join(const api::Subscription& subscription, std::weak_ptr<StreamSubscriber> subscriber) {
  std::lock_guard lock(mutex_);
  const Id id = next_id_++;
  Client& c = clients_[id];
  c.subscription = subscription;
  c.subscriber = std::move(subscriber);
  c.cursor = next_seq_;
  c.tick_seen = tick_.version;  // frames from now on
  c.decision_seen = decision_.version;
  recompute_rates();
  return id;
}

bool StreamChannel::leave(Id id) {
  std::optional<Client> gone;  // its frames are freed after the lock is released
  std::lock_guard lock(mutex_);
  if (auto it = clients_.find(id); it != clients_.end()) {
    for (int k = 0; k < api::k_frame_kinds; ++k)
      if ((it->second.listed & (1U << static_cast<unsigned>(k))) != 0) std::erase(waiters_[k], id);
    gone = std::move(it->second);
    clients_.erase(it);
    recompute_rates();
  }
  return clients_.empty();
}

bool StreamChannel::empty() const {
  std::lock_guard lock(mutex_);
  return clients_.empty();
}

std::size_t StreamChannel::size() const {
  std::lock_guard lock(mutex_);
  return clients_.size();
}

double StreamChannel::wanted_rate(api::FrameKind kind) const {
  std::lock_guard lock(mutex_);
  return max_rate_[static_cast<int>(kind)];
}

std::size_t StreamChannel::log_bytes() const {
  std::lock_guard lock(mutex_);
  return log_bytes_;
}

std::size_t StreamChannel::backlog_bytes(Id id) const {
  std::lock_guard lock(mutex_);
  auto it = clients_.find(id);
  return it == clients_.end() ? 0 : it->second.essential_bytes;
}

void StreamChannel::recompute_rates() {
  std::fill(std::begin(max_rate_), std::end(max_rate_), 0.0);
  every_decision_clients_ = 0;
  for (const auto& [id, c] : clients_) {
    const auto& s = c.subscription;
    if (s.every_decision && s.wants(api::FrameKind::decision)) ++every_decision_clients_;
    auto raise = [&](api::FrameKind k, double hz) {
      if (s.wants(k)) max_rate_[static_cast<int>(k)] = std::max(max_rate_[static_cast<int>(k)], hz);
    };
    raise(api::FrameKind::tick, s.tick_hz);
    raise(api::FrameKind::decision, s.every_decision ? std::numeric_limits<double>::infinity() : s.decision_hz);
    for (auto k : {api::FrameKind::episode, api::FrameKind::priorities, api::FrameKind::run, api::FrameKind::link})
      raise(k, 1.0);  // wanted at every occurrence
  }
}

void StreamChannel::publish(api::Frame frame, StreamClock::time_point now) {
  std::vector<std::shared_ptr<StreamSubscriber>> woken;  // declared before the lock: they may be the last owners
  {
    std::lock_guard lock(mutex_);
    const auto kind = frame.kind;
    if (kind == api::FrameKind::tick || (kind == api::FrameKind::decision && every_decision_clients_ == 0)) {
      auto& latest = kind == api::FrameKind::tick ? tick_ : decision_;
      ++latest.version;
      latest.text = std::move(frame.text);
    } else {
      if (kind == api::FrameKind::decision) {
        ++decision_.version;
        decision_.text = frame.text;
      }
      const std::size_t bytes = (frame.text ? frame.text->size() : 0) + sizeof(Entry);
      log_.push_back({next_seq_++, now, std::move(frame), bytes});
      log_bytes_ += bytes;
    }
    auto& list = waiters_[static_cast<int>(kind)];
    for (const Id id : list) {
      auto it = clients_.find(id);
      if (it == clients_.end()) continue;
      Client& c = it->second;
      c.listed &= ~bit(kind);
      if ((c.waiting & bit(kind)) == 0) continue;
      c.waiting = 0;
      if (auto s = c.subscriber.lock()) woken.push_back(std::move(s));
    }
    list.clear();
    trim();
  }
  for (const auto& s : woken) s->wake();
}

void StreamChannel::trim() {
  if (log_bytes_ > limits_.log_bytes) {
    // Clients that have not pulled for a while get what they missed in their own queue, where
    // episodes merge into one batch; the log starts again.
    for (auto& [id, c] : clients_) read_log(c);
    log_.clear();
    log_bytes_ = 0;
    trim_at_ = 256;
    return;
  }
  if (log_.size() < trim_at_) return;
  std::uint64_t oldest = next_seq_;
  for (const auto& [id, c] : clients_) oldest = std::min(oldest, c.cursor);
  while (!log_.empty() && log_.front().seq < oldest) {
    log_bytes_ -= log_.front().bytes;
    log_.pop_front();
  }
  trim_at_ = std::max<std::size_t>(256, 2 * log_.size());
}

void StreamChannel::add_episode(Client& c, const Entry& e) {
  const auto& summary = e.frame.episode;
  if (!summary) return;
  auto& items = c.items;
  // A batch holds one run's episodes: a new run seals the last one.
  if (!items.empty() && items.back().batch && items.back().batch->run_id != summary->run_id) items.back().sealed = true;
  if (c.subscription.episode_hz > 0) {
    if (!items.empty() && items.back().batch && !items.back().sealed) {
      items.back().batch->add(*summary, e.frame.text);
      return;
    }
    Item item;
    item.kind = api::FrameKind::episode;
    item.at = e.at;
    item.batch.emplace();
    item.batch->add(*summary, e.frame.text);
    items.push_back(std::move(item));
    return;
  }
  // Every episode, one by one, unless the client has fallen behind: then its unsent ones
  // become one batch (with the batch before them, if that one is unsent too).
  Item item;
  item.kind = api::FrameKind::episode;
  item.at = e.at;
  item.text = e.frame.text;
  item.episode = summary;
  items.push_back(std::move(item));
  std::size_t singles = 0;
  while (singles < items.size() && items[items.size() - 1 - singles].episode &&
         items[items.size() - 1 - singles].episode->run_id == summary->run_id)
    ++singles;
  if (singles <= limits_.individual_episodes) return;
  const std::size_t start = items.size() - singles;
  const bool into_previous = start > 0 && items[start - 1].batch && !items[start - 1].sealed &&
                             items[start - 1].batch->run_id == summary->run_id;
  Item merged;
  if (!into_previous) {
    merged.kind = api::FrameKind::episode;
    merged.at = items[start].at;
    merged.batch.emplace();
  }
  EpisodeBatch& batch = into_previous ? *items[start - 1].batch : *merged.batch;
  for (std::size_t i = start; i < items.size(); ++i) batch.add(*items[i].episode, items[i].text);
  items.erase(items.begin() + static_cast<std::ptrdiff_t>(start), items.end());
  if (!into_previous) items.push_back(std::move(merged));
}

void StreamChannel::read_log(Client& c) {
  if (c.overflow || log_.empty() || c.cursor >= next_seq_) {
    c.cursor = next_seq_;
    return;
  }
  const auto& s = c.subscription;
  std::size_t i = c.cursor > log_.front().seq ? static_cast<std::size_t>(c.cursor - log_.front().seq) : 0;
  for (; i < log_.size(); ++i) {
    const Entry& e = log_[i];
    const auto kind = e.frame.kind;
    if (kind == api::FrameKind::episode) {
      if (s.wants(kind)) add_episode(c, e);
      continue;
    }
    if (kind == api::FrameKind::decision) {
      if (!s.every_decision || !s.wants(kind)) continue;
      Item item;
      item.kind = kind;
      item.at = e.at;
      item.text = e.frame.text;
      c.items.push_back(std::move(item));
      // Behind by more than it can take: the oldest unsent decision goes (the latest win).
      if (++c.decisions > limits_.individual_decisions) {
        auto oldest = std::find_if(c.items.begin(), c.items.end(),
                                   [](const Item& x) { return x.kind == api::FrameKind::decision; });
        c.items.erase(oldest);
        --c.decisions;
      }
      continue;
    }
    if (!s.wants(kind)) {
      const bool tail_batch = !c.items.empty() && c.items.back().batch && !c.items.back().sealed;
      if (e.frame.barrier && tail_batch) c.items.back().sealed = true;
      continue;
    }
    Item item;
    item.kind = kind;
    item.at = e.at;
    item.text = e.frame.text;
    item.bytes = e.bytes;
    c.essential_bytes += e.bytes;
    ++c.essential_frames;
    // A frame that is not a barrier overtakes the episodes still waiting, which then go on
    // merging into one batch; a barrier (a run's status changing) waits behind them, so that
    // a run's episodes come before its end.
    auto at = c.items.end();
    if (!e.frame.barrier)
      while (at != c.items.begin() && (std::prev(at)->episode || (std::prev(at)->batch && !std::prev(at)->sealed))) --at;
    c.items.insert(at, std::move(item));
    if (c.essential_bytes > limits_.backlog_bytes || c.essential_frames > limits_.backlog_frames) {
      c.overflow = "cannot keep up: more than " + std::to_string(limits_.backlog_frames) + " frames or " +
                   std::to_string(limits_.backlog_bytes >> 10) + " KiB of run, priorities and link frames waiting";
      c.items.clear();
      c.essential_bytes = c.essential_frames = 0;
      break;
    }
  }
  c.cursor = next_seq_;
}

StreamChannel::Next StreamChannel::next(Id id, StreamClock::time_point now) {
  Next out;
  std::lock_guard lock(mutex_);
  auto it = clients_.find(id);
  if (it == clients_.end()) return out;
  Client& c = it->second;
  const auto& s = c.subscription;
  c.waiting = 0;
  read_log(c);
  if (c.overflow) {
    out.close = *c.overflow;
    return out;
  }
  for (const auto& item : c.items) {
    if (!essential(item.kind)) continue;
    if (now - item.at > limits_.timeout) {
      out.close = "cannot keep up: a " + std::string(api::to_string(item.kind)) + " frame waited more than " +
                  std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(limits_.timeout).count()) +
                  " ms";
      return out;
    }
    break;  // the oldest one is the first
  }
  auto earliest = [&](StreamClock::time_point t) { out.retry_at = out.retry_at ? std::min(*out.retry_at, t) : t; };
  bool batch_waits = false;
  if (!c.items.empty()) {
    Item& front = c.items.front();
    if (essential(front.kind) || front.episode || front.kind == api::FrameKind::decision) {
      out.frame = std::move(front.text);
      out.kind = front.kind;
      if (essential(front.kind)) {
        c.essential_bytes -= front.bytes;
        --c.essential_frames;
      }
      if (front.kind == api::FrameKind::decision) --c.decisions;
      c.items.pop_front();
      return out;
    }
    const bool gathering = c.items.size() == 1 && !front.sealed && s.episode_hz > 0;
    const auto due = c.last_batch + period(s.episode_hz > 0 ? s.episode_hz : api::Subscription::k_max_hz);
    if (!gathering || now >= due) {
      out.frame = std::make_shared<const std::string>(front.batch->render(agent_));
      out.kind = api::FrameKind::episode;
      out.batch = true;
      c.last_batch = now;
      c.items.pop_front();
      return out;
    }
    earliest(due);
    batch_waits = true;
  }
  // The latest decision and tick, each at most at its rate.
  bool decision_waits = false, tick_waits = false;
  for (auto [kind, hz, latest, seen, last, waits] :
       {std::tuple{api::FrameKind::decision, s.decision_hz, &decision_, &c.decision_seen, &c.last_decision, &decision_waits},
        std::tuple{api::FrameKind::tick, s.tick_hz, &tick_, &c.tick_seen, &c.last_tick, &tick_waits}}) {
    if (!s.wants(kind) || hz <= 0 || latest->version == *seen) continue;
    if (kind == api::FrameKind::decision && s.every_decision) continue;  // from its queue
    const auto due = *last + period(hz);
    if (now >= due) {
      *seen = latest->version;
      *last = now;
      out.frame = latest->text;
      out.kind = kind;
      return out;
    }
    earliest(due);
    *waits = true;
  }
  // Nothing to send now: wake on what could be sent at once when it comes.
  unsigned mask = k_essential & s.types;
  if (s.wants(api::FrameKind::episode) && !batch_waits) mask |= bit(api::FrameKind::episode);
  if (s.wants(api::FrameKind::decision) && (s.decision_hz > 0 || s.every_decision) && !decision_waits)
    mask |= bit(api::FrameKind::decision);
  if (s.wants(api::FrameKind::tick) && s.tick_hz > 0 && !tick_waits) mask |= bit(api::FrameKind::tick);
  c.waiting = mask;
  for (int k = 0; k < api::k_frame_kinds; ++k) {
    const unsigned b = 1U << static_cast<unsigned>(k);
    if ((mask & b) != 0 && (c.listed & b) == 0) {
      waiters_[k].push_back(id);
      c.listed |= b;
    }
  }
  return out;
}

}  // namespace sanrl::server
