#include "server/stream_channel.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

namespace sanrl::server {
namespace {

constexpr unsigned bit(int kind) { return 1U << static_cast<unsigned>(kind); }
constexpr unsigned bit(api::FrameKind kind) { return bit(static_cast<int>(kind)); }
constexpr unsigned k_essential = bit(api::FrameKind::priorities) | bit(api::FrameKind::run) | bit(api::FrameKind::link);

bool essential(api::FrameKind kind) { return (bit(kind) & k_essential) != 0; }

// The first element of a seq-ordered deque at or after seq.
template <class Deque, class Seq>
auto from(Deque& d, std::uint64_t seq, Seq seq_of) {
  return std::partition_point(d.begin(), d.end(), [&](const auto& x) { return seq_of(x) < seq; });
}

}  // namespace

void EpisodeBatch::add(const api::EpisodeSummary& e, std::size_t outcome, std::size_t mode) {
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
  if (outcomes.size() <= outcome) outcomes.resize(outcome + 1, 0);
  if (modes.size() <= mode) modes.resize(mode + 1, 0);
  ++outcomes[outcome];
  ++modes[mode];
  wall_time = e.wall_time;
}

void EpisodeBatch::merge(const EpisodeBatch& later) {
  if (later.count == 0) return;
  if (count == 0) {
    *this = later;
    return;
  }
  last = later.last;
  count += later.count;
  reward_sum += later.reward_sum;
  reward_min = std::min(reward_min, later.reward_min);
  reward_max = std::max(reward_max, later.reward_max);
  if (component_sums.size() < later.component_sums.size()) component_sums.resize(later.component_sums.size(), 0.0);
  for (std::size_t g = 0; g < later.component_sums.size(); ++g) component_sums[g] += later.component_sums[g];
  for (auto [mine, theirs] : {std::pair{&outcomes, &later.outcomes}, std::pair{&modes, &later.modes}}) {
    if (mine->size() < theirs->size()) mine->resize(theirs->size(), 0);
    for (std::size_t k = 0; k < theirs->size(); ++k) (*mine)[k] += (*theirs)[k];
  }
  wall_time = later.wall_time;
  last_episode = later.last_episode;
}

namespace {

// The numbers of a batch, written directly: a client of batches gets several a second and
// there may be hundreds of them. Doubles are written shortest-exact, as nlohmann writes them.
void put(std::string& out, double v) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
  // nlohmann writes integral doubles with ".0"; keep them numbers of the same look.
  if (std::find_if(buf, r.ptr, [](char ch) { return ch == '.' || ch == 'e' || ch == 'n' || ch == 'i'; }) == r.ptr)
    out += ".0";
}

void put(std::string& out, std::int64_t v) {
  char buf[24];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

void put_key(std::string& out, const std::string& name) {
  out += nlohmann::json(name).dump();  // escaped as JSON
  out += ':';
}

}  // namespace

std::string EpisodeBatch::render(std::int64_t agent) const {
  const double n = static_cast<double>(count);
  std::string out;
  out.reserve(512 + (last_episode ? last_episode->size() : 0));
  out += "{\"type\":\"episodes\",\"agent_id\":";
  put(out, agent);
  out += ",\"wall_time\":";
  put(out, wall_time);
  out += ",\"run_id\":";
  put(out, run_id);
  out += ",\"first\":";
  put(out, first);
  out += ",\"last\":";
  put(out, last);
  out += ",\"count\":";
  put(out, count);
  out += ",\"reward\":{\"mean\":";
  put(out, reward_sum / n);
  out += ",\"min\":";
  put(out, reward_min);
  out += ",\"max\":";
  put(out, reward_max);
  out += "},\"components\":{";
  for (std::size_t g = 0; g < component_sums.size(); ++g) {
    if (g > 0) out += ',';
    put_key(out, component_names && g < component_names->size() ? (*component_names)[g] : std::to_string(g));
    put(out, component_sums[g] / n);
  }
  for (auto [key, counts] : {std::pair{"},\"outcomes\":{", &outcomes}, std::pair{"},\"modes\":{", &modes}}) {
    out += key;
    bool any = false;
    for (std::size_t k = 0; k < counts->size(); ++k) {
      if ((*counts)[k] == 0) continue;
      if (any) out += ',';
      any = true;
      put_key(out, labels && k < labels->size() ? (*labels)[k] : std::to_string(k));
      put(out, (*counts)[k]);
    }
  }
  out += "},\"last_episode\":";
  out += last_episode ? *last_episode : std::string("null");
  out += '}';
  return out;
}

std::optional<RenderedBatch> parse_episodes_frame(std::string_view text) {
  // Components are read in the order of their names (as an `episode` frame's are, its object
  // being written sorted), so that batches and episodes of one relay add up goal by goal.
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.value("type", std::string()) != "episodes") return std::nullopt;
  auto number = [](const nlohmann::json& v) {
    return v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN();  // null: not finite
  };
  auto integer = [](const nlohmann::json& o, const char* key) -> std::optional<std::int64_t> {
    auto it = o.find(key);
    if (it == o.end() || !it->is_number_integer()) return std::nullopt;
    return it->get<std::int64_t>();
  };
  const auto first = integer(j, "first"), last = integer(j, "last"), count = integer(j, "count"),
             run = integer(j, "run_id");
  const auto reward = j.find("reward");
  if (!first || !last || !count || !run || *count <= 0 || reward == j.end() || !reward->is_object())
    return std::nullopt;
  RenderedBatch r;
  EpisodeBatch& b = r.batch;
  b.first = *first;
  b.last = *last;
  b.count = *count;
  b.run_id = *run;
  const double n = static_cast<double>(*count);
  b.reward_sum = number(reward->value("mean", nlohmann::json())) * n;
  b.reward_min = number(reward->value("min", nlohmann::json()));
  b.reward_max = number(reward->value("max", nlohmann::json()));
  if (auto w = j.find("wall_time"); w != j.end()) b.wall_time = number(*w);
  if (auto c = j.find("components"); c != j.end() && c->is_object()) {
    auto names = std::make_shared<std::vector<std::string>>();
    for (auto it = c->begin(); it != c->end(); ++it) {
      names->push_back(it.key());
      b.component_sums.push_back(number(it.value()) * n);
    }
    b.component_names = std::move(names);
  }
  for (auto [key, out] : {std::pair{"outcomes", &r.outcomes}, std::pair{"modes", &r.modes}}) {
    auto o = j.find(key);
    if (o == j.end() || !o->is_object()) continue;
    for (auto it = o->begin(); it != o->end(); ++it)
      if (it->is_number_integer()) out->emplace_back(it.key(), it->get<std::int64_t>());
  }
  if (auto e = j.find("last_episode"); e != j.end() && e->is_object())
    b.last_episode = std::make_shared<const std::string>(e->dump());
  return r;
}

StreamChannel::StreamChannel(std::int64_t agent, StreamLimits limits) : agent_(agent), limits_(limits) {}

StreamClock::duration StreamChannel::period(double hz) {
  // Rates come from the query, at least api::Subscription::k_min_hz; a day at most besides.
  const double seconds = std::min(1.0 / std::max(hz, api::Subscription::k_min_hz), 86400.0);
  return std::chrono::duration_cast<StreamClock::duration>(std::chrono::duration<double>(seconds));
}

StreamChannel::Id StreamChannel::join(const api::Subscription& subscription, std::weak_ptr<StreamSubscriber> subscriber) {
  std::lock_guard lock(mutex_);
  const Id id = next_id_++;
  Client& c = clients_[id];
  c.subscription = subscription;
  c.subscriber = std::move(subscriber);
  c.single_episodes = subscription.wants(api::FrameKind::episode) && subscription.episode_hz <= 0;
  c.every_decision = subscription.wants(api::FrameKind::decision) && subscription.every_decision;
  // Frames from now on: a bucket already gathering is for the clients that were there.
  c.cursor = c.decision_cursor = next_seq_;
  if (open_ && !reads_singles(c)) c.cursor = open_->last_seq + 1;
  c.tick_seen = tick_.version;
  c.decision_seen = decision_.version;
  recompute_rates();
  return id;
}

void StreamChannel::set_waiting(Client& c, unsigned mask) {
  bucket_waiting_ += ((mask & bit(k_bucket)) != 0 ? 1 : 0) - ((c.waiting & bit(k_bucket)) != 0 ? 1 : 0);
  c.waiting = mask;
}

bool StreamChannel::leave(Id id) {
  std::optional<Client> gone;  // its frames are freed after the lock is released
  std::lock_guard lock(mutex_);
  if (auto it = clients_.find(id); it != clients_.end()) {
    set_waiting(it->second, 0);
    for (int k = 0; k <= k_bucket; ++k)
      if ((it->second.listed & bit(k)) != 0) std::erase(waiters_[k], id);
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
  return bytes_;
}

std::size_t StreamChannel::backlog_bytes(Id id) const {
  std::lock_guard lock(mutex_);
  auto it = clients_.find(id);
  return it == clients_.end() ? 0 : it->second.essential_bytes;
}

void StreamChannel::recompute_rates() {
  std::fill(std::begin(max_rate_), std::end(max_rate_), 0.0);
  single_episode_clients_ = every_decision_clients_ = 0;
  for (const auto& [id, c] : clients_) {
    const auto& s = c.subscription;
    single_episode_clients_ += c.single_episodes ? 1 : 0;
    every_decision_clients_ += c.every_decision ? 1 : 0;
    auto raise = [&](api::FrameKind k, double hz) {
      if (s.wants(k)) max_rate_[static_cast<int>(k)] = std::max(max_rate_[static_cast<int>(k)], hz);
    };
    raise(api::FrameKind::tick, s.tick_hz);
    raise(api::FrameKind::decision, c.every_decision ? std::numeric_limits<double>::infinity() : s.decision_hz);
    raise(api::FrameKind::episode, c.single_episodes ? std::numeric_limits<double>::infinity() : s.episode_hz);
    for (auto k : {api::FrameKind::priorities, api::FrameKind::run, api::FrameKind::link})
      raise(k, 1.0);  // wanted at every occurrence
  }
}

std::uint16_t StreamChannel::label(const std::string& name) {
  const auto& names = *labels_;
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return static_cast<std::uint16_t>(k);
  if (names.size() >= 0xFFFF) return 0;
  auto grown = std::make_shared<std::vector<std::string>>(names);  // batches being rendered keep the old one
  grown->push_back(name);
  labels_ = std::move(grown);
  return static_cast<std::uint16_t>(labels_->size() - 1);
}

void StreamChannel::wake(int kind, Woken& woken) {
  auto& list = waiters_[kind];
  for (const Id id : list) {
    auto it = clients_.find(id);
    if (it == clients_.end()) continue;
    Client& c = it->second;
    c.listed &= ~bit(kind);
    if ((c.waiting & bit(kind)) == 0) continue;
    set_waiting(c, 0);
    if (auto s = c.subscriber.lock()) woken.push_back(std::move(s));
  }
  list.clear();
}

void StreamChannel::close_bucket(Woken& woken) {
  if (!open_) return;
  // Its last episode's frame, built once here for every client of its batches.
  if (open_->last) open_->batch.last_episode = std::make_shared<const std::string>(api::episode_frame(*open_->last));
  open_->last.reset();
  bytes_ += sizeof(Bucket);
  buckets_.push_back(std::move(*open_));
  open_.reset();
  wake(k_bucket, woken);
}

void StreamChannel::publish(api::Frame frame, StreamClock::time_point now) {
  Woken woken;  // declared before the lock: they may be the last owners
  // A relayed `episodes` batch, read before the lock.
  std::optional<RenderedBatch> relayed;
  if (frame.kind == api::FrameKind::episode && !frame.episode) {
    if (frame.text) relayed = parse_episodes_frame(*frame.text);
    if (!relayed || relayed->batch.count <= 0) return;
  }
  {
    std::lock_guard lock(mutex_);
    const auto kind = frame.kind;
    const std::size_t bytes = (frame.text ? frame.text->size() : 0) + sizeof(Entry);
    if (kind == api::FrameKind::tick || kind == api::FrameKind::decision || kind == api::FrameKind::episode) {
      // How often they come (a moving average), so that clients know whether to wait on a timer.
      const int k = static_cast<int>(kind);
      if (last_publish_[k] != StreamClock::time_point{})
        interval_[k] = interval_[k] == StreamClock::duration::max() ? now - last_publish_[k]
                                                                   : (3 * interval_[k] + (now - last_publish_[k])) / 4;
      last_publish_[k] = now;
    }
    if (kind == api::FrameKind::tick) {
      ++tick_.version;
      tick_.text = std::move(frame.text);
    } else if (kind == api::FrameKind::decision) {
      ++decision_.version;
      decision_.text = frame.text;
      if (every_decision_clients_ > 0) {
        singles_.push_back({next_seq_++, now, std::move(frame), bytes});
        bytes_ += bytes;
      }
    } else if (relayed) {
      EpisodeBatch& b = relayed->batch;
      for (auto [counts, named] : {std::pair{&b.outcomes, &relayed->outcomes}, std::pair{&b.modes, &relayed->modes}}) {
        for (const auto& [name, n] : *named) {
          const std::size_t k = label(name);
          if (counts->size() <= k) counts->resize(k + 1, 0);
          (*counts)[k] += n;
        }
      }
      const auto seq = next_seq_++;
      close_bucket(woken);  // the episodes before it come before it
      if (single_episode_clients_ > 0) {
        Entry e{seq, now, frame, frame.text->size() + sizeof(Entry)};
        e.batch = std::make_shared<const EpisodeBatch>(b);
        bytes_ += e.bytes;
        singles_.push_back(std::move(e));
      }
      bytes_ += sizeof(Bucket);
      buckets_.push_back(Bucket{seq, seq, now, std::move(b), {}});
      wake(k_bucket, woken);
    } else if (kind == api::FrameKind::episode && frame.episode) {
      const auto& e = *frame.episode;
      const auto outcome = label(e.outcome), mode = label(e.mode);
      const auto seq = next_seq_++;
      // A bucket holds one run's episodes, from at most 10 ms.
      if (open_ && (open_->batch.run_id != e.run_id || now - open_->at >= k_bucket_age)) close_bucket(woken);
      if (!open_) open_ = Bucket{seq, seq, now, {}, {}};
      open_->batch.add(e, outcome, mode);
      open_->last = frame.episode;
      open_->last_seq = seq;
      // Full, or a client of batches is waiting with nothing to send: it goes now.
      if (open_->batch.count >= k_bucket_episodes || bucket_waiting_ > 0) close_bucket(woken);
      if (single_episode_clients_ > 0) {
        frame.text = std::make_shared<const std::string>(api::episode_frame(e));
        const std::size_t episode_bytes = frame.text->size() + sizeof(Entry);
        singles_.push_back({seq, now, std::move(frame), episode_bytes, outcome, mode});
        bytes_ += episode_bytes;
      }
    } else {
      close_bucket(woken);  // the episodes before a run, priorities or link frame come before it
      essentials_.push_back({next_seq_++, now, std::move(frame), bytes});
      bytes_ += bytes;
    }
    wake(static_cast<int>(kind), woken);
    trim();
  }
  for (const auto& s : woken) s->wake();
}

void StreamChannel::trim() {
  if (bytes_ > limits_.log_bytes) {
    // Clients that have not pulled for a while get what they missed in their own queue,
    // where episodes merge into batches; the logs start again.
    for (auto& [id, c] : clients_) read_logs(c);
    essentials_.clear();
    singles_.clear();
    buckets_.clear();
    bytes_ = 0;
    trim_at_ = 256;
    return;
  }
  if (essentials_.size() + singles_.size() + buckets_.size() < trim_at_) return;
  std::uint64_t all = next_seq_, batches = next_seq_, singles = next_seq_;
  for (const auto& [id, c] : clients_) {
    all = std::min(all, c.cursor);
    if (c.subscription.wants(api::FrameKind::episode) && !c.single_episodes) batches = std::min(batches, c.cursor);
    if (c.single_episodes) singles = std::min(singles, c.cursor);
    if (c.every_decision) singles = std::min(singles, c.single_episodes ? c.cursor : c.decision_cursor);
  }
  while (!essentials_.empty() && essentials_.front().seq < all) {
    bytes_ -= essentials_.front().bytes;
    essentials_.pop_front();
  }
  while (!singles_.empty() && singles_.front().seq < singles) {
    bytes_ -= singles_.front().bytes;
    singles_.pop_front();
  }
  while (!buckets_.empty() && buckets_.front().last_seq < batches) {
    bytes_ -= sizeof(Bucket);
    buckets_.pop_front();
  }
  trim_at_ = std::max<std::size_t>(256, 2 * (essentials_.size() + singles_.size() + buckets_.size()));
}

void StreamChannel::add_essential(Client& c, const Entry& e) {
  const auto& s = c.subscription;
  const auto kind = e.frame.kind;
  if (!s.wants(kind)) {
    // Not wanted, but a barrier still ends the batch before it.
    if (e.frame.barrier && !c.items.empty() && c.items.back().batch) c.items.back().sealed = true;
    return;
  }
  Item item;
  item.kind = kind;
  item.at = e.at;
  item.text = e.frame.text;
  item.bytes = e.bytes;
  item.seq = e.seq;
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
    c.decisions.clear();
    c.essential_bytes = c.essential_frames = 0;
  }
}

void StreamChannel::add_bucket(Client& c, const Bucket& b) {
  auto& items = c.items;
  if (!items.empty() && items.back().batch && !items.back().sealed && items.back().batch->run_id == b.batch.run_id) {
    items.back().batch->merge(b.batch);
    return;
  }
  if (!items.empty() && items.back().batch) items.back().sealed = true;  // a batch holds one run's episodes
  Item item;
  item.kind = api::FrameKind::episode;
  item.at = b.at;
  item.batch = b.batch;
  item.seq = b.first_seq;
  items.push_back(std::move(item));
}

void StreamChannel::add_single(Client& c, const Entry& e) {
  auto& items = c.items;
  if (e.frame.kind == api::FrameKind::decision) {
    if (!c.every_decision) return;
    c.decisions.emplace_back(e.seq, e.frame.text);
    // Behind by more than it can take: the oldest unsent decision goes (the latest win).
    if (c.decisions.size() > limits_.individual_decisions) c.decisions.pop_front();
    return;
  }
  if (!c.single_episodes) return;
  if (e.batch) {
    // A relayed batch: merged into the batch at the queue's tail if it still gathers this
    // run's episodes, else a batch of its own.
    if (!items.empty() && items.back().batch && !items.back().sealed && items.back().batch->run_id == e.batch->run_id) {
      items.back().batch->merge(*e.batch);
      return;
    }
    if (!items.empty() && items.back().batch) items.back().sealed = true;
    Item item;
    item.kind = api::FrameKind::episode;
    item.at = e.at;
    item.batch = *e.batch;
    item.seq = e.seq;
    items.push_back(std::move(item));
    return;
  }
  if (!e.frame.episode) return;
  const auto& summary = e.frame.episode;
  if (!items.empty() && items.back().batch && items.back().batch->run_id != summary->run_id) items.back().sealed = true;
  // Every episode, one by one, unless the client has fallen behind: then its unsent ones
  // become one batch (with the batch before them, if that one is unsent too).
  Item item;
  item.kind = api::FrameKind::episode;
  item.at = e.at;
  item.text = e.frame.text;
  item.episode = summary;
  item.outcome = e.outcome;
  item.mode = e.mode;
  item.seq = e.seq;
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
    merged.seq = items[start].seq;
    merged.batch.emplace();
  }
  EpisodeBatch& batch = into_previous ? *items[start - 1].batch : *merged.batch;
  for (std::size_t i = start; i < items.size(); ++i) {
    batch.add(*items[i].episode, items[i].outcome, items[i].mode);
    batch.last_episode = items[i].text;
  }
  items.erase(items.begin() + static_cast<std::ptrdiff_t>(start), items.end());
  if (!into_previous) items.push_back(std::move(merged));
}

void StreamChannel::read_logs(Client& c) {
  const std::uint64_t end = c.single_episodes || !open_ ? next_seq_ : open_->first_seq;
  if (c.overflow) {
    c.cursor = c.decision_cursor = next_seq_;
    return;
  }
  // The next of each log it reads, merged in their one order.
  const bool batches = c.subscription.wants(api::FrameKind::episode) && !c.single_episodes;
  auto e = from(essentials_, c.cursor, [](const Entry& x) { return x.seq; });
  auto b = batches ? from(buckets_, c.cursor, [](const Bucket& x) { return x.first_seq; }) : buckets_.end();
  const std::uint64_t singles_from = c.single_episodes ? c.cursor : c.decision_cursor;
  auto s = reads_singles(c) ? from(singles_, singles_from, [](const Entry& x) { return x.seq; }) : singles_.end();
  constexpr auto none = std::numeric_limits<std::uint64_t>::max();
  for (;;) {
    const auto es = e != essentials_.end() ? e->seq : none;
    const auto bs = b != buckets_.end() ? b->first_seq : none;
    const auto ss = s != singles_.end() ? s->seq : none;
    const auto first = std::min({es, bs, ss});
    if (first == none) break;
    if (first == es) {
      add_essential(c, *e++);
      if (c.overflow) break;
    } else if (first == bs) {
      add_bucket(c, *b++);
    } else {
      add_single(c, *s++);
    }
  }
  c.cursor = c.overflow ? next_seq_ : std::max(c.cursor, end);
  c.decision_cursor = next_seq_;
}

StreamClock::time_point StreamChannel::batch_due(const Client& c) const {
  return c.last_batch + period(c.subscription.episode_hz > 0 ? c.subscription.episode_hz : api::Subscription::k_max_hz);
}

// Nothing more to send now: when to ask again, and what wakes it before. A kind whose rate
// allows nothing yet waits for the time it does, on the client's timer, when there is
// something new or something new will surely have come by then (frames come faster than the
// rate: the run thread then wakes only clients that would send at once); otherwise for the
// next frame to wake it (frames come slower than the rate: no timer fires for nothing).
void StreamChannel::wait(Client& c, Id id, StreamClock::time_point now, Next& n) {
  const auto& s = c.subscription;
  auto earliest = [&](StreamClock::time_point t) { n.retry_at = n.retry_at ? std::min(*n.retry_at, t) : t; };
  auto surely_by = [&](api::FrameKind kind, double hz) { return interval_[static_cast<int>(kind)] < period(hz); };
  unsigned mask = k_essential & s.types;
  if (c.single_episodes) mask |= bit(api::FrameKind::episode);
  if (c.every_decision) mask |= bit(api::FrameKind::decision);
  const bool batches = s.wants(api::FrameKind::episode) && !c.single_episodes;
  if (batches) {
    const auto due = batch_due(c);
    if (s.episode_hz > 0 && now < due &&
        (!c.items.empty() || open_ || surely_by(api::FrameKind::episode, s.episode_hz))) {
      earliest(due);
    } else {
      mask |= bit(k_bucket);
      // A bucket is gathering that this client will want: ask again when it is old enough.
      if (open_) earliest(open_->at + k_bucket_age);
    }
  }
  for (auto [kind, hz, latest, seen, last] :
       {std::tuple{api::FrameKind::decision, s.decision_hz, &decision_, c.decision_seen, c.last_decision},
        std::tuple{api::FrameKind::tick, s.tick_hz, &tick_, c.tick_seen, c.last_tick}}) {
    if (!s.wants(kind) || hz <= 0 || (kind == api::FrameKind::decision && c.every_decision)) continue;
    const auto due = last + period(hz);
    if (now < due && (latest->version != seen || surely_by(kind, hz)))
      earliest(due);
    else
      mask |= bit(kind);
  }
  set_waiting(c, mask);
  for (int k = 0; k <= k_bucket; ++k) {
    if ((mask & bit(k)) != 0 && (c.listed & bit(k)) == 0) {
      waiters_[k].push_back(id);
      c.listed |= bit(k);
    }
  }
}

StreamChannel::Next StreamChannel::next(Id id, StreamClock::time_point now) {
  Next out;
  Woken woken;  // declared before the lock: they may be the last owners
  {
    std::lock_guard lock(mutex_);
    auto it = clients_.find(id);
    if (it == clients_.end()) return out;
    Client& c = it->second;
    const auto& s = c.subscription;
    set_waiting(c, 0);
    read_logs(c);
    const bool batches = s.wants(api::FrameKind::episode) && !c.single_episodes;
    // A bucket gathering for longer than its age, or one this client would send now while it
    // has nothing else of episodes: closed, and read.
    const bool pending_batch = !c.items.empty() && c.items.back().batch;
    if (batches && open_ && (now - open_->at >= k_bucket_age || (!pending_batch && now >= batch_due(c)))) {
      close_bucket(woken);
      read_logs(c);
    }
    out = pick(c, now);
    if (out.close) return out;
    // Is anything else to be sent now? If not, the client waits from the moment this frame is
    // written, without asking again (half the locking when frames come one at a time).
    const bool gated_tail = c.items.size() == 1 && c.items.front().batch && !c.items.front().sealed &&
                            s.episode_hz > 0 && now < batch_due(c);
    out.more = (!c.items.empty() && !gated_tail) || !c.decisions.empty();
    for (auto [kind, hz, latest, seen, last] :
         {std::tuple{api::FrameKind::decision, s.decision_hz, &decision_, c.decision_seen, c.last_decision},
          std::tuple{api::FrameKind::tick, s.tick_hz, &tick_, c.tick_seen, c.last_tick}}) {
      if (s.wants(kind) && hz > 0 && !(kind == api::FrameKind::decision && c.every_decision) &&
          latest->version != seen && now >= last + period(hz))
        out.more = true;
    }
    if (!out.frame && !out.batch) out.more = false;
    if (!out.more) wait(c, id, now, out);
  }
  for (const auto& w : woken) w->wake();
  return out;
}

StreamChannel::Next StreamChannel::drain(Id id) {
  Next out;
  Woken woken;  // declared before the lock: they may be the last owners
  {
    std::lock_guard lock(mutex_);
    auto it = clients_.find(id);
    if (it == clients_.end()) return out;
    Client& c = it->second;
    set_waiting(c, 0);
    if (open_) close_bucket(woken);
    read_logs(c);
    if (c.overflow || c.items.empty()) return out;
    Item& front = c.items.front();
    if (front.batch) {
      out.batch = std::move(front.batch);
      out.batch->labels = labels_;
    } else {
      out.frame = std::move(front.text);
    }
    out.kind = front.kind;
    if (essential(front.kind)) {
      c.essential_bytes -= front.bytes;
      --c.essential_frames;
    }
    c.items.pop_front();
    out.more = !c.items.empty();
  }
  for (const auto& w : woken) w->wake();
  return out;
}

void StreamChannel::end(const std::string& reason) {
  Woken woken;  // declared before the lock: they may be the last owners
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, c] : clients_) {
      read_logs(c);  // what it is owed comes first, then the close
      c.ended = reason;
      set_waiting(c, 0);
      if (auto sub = c.subscriber.lock()) woken.push_back(std::move(sub));
    }
  }
  for (const auto& w : woken) w->wake();
}

// The frame to send now, taken from the client's queue or the latest tick and decision.
StreamChannel::Next StreamChannel::pick(Client& c, StreamClock::time_point now) {
  Next n;
  const auto& s = c.subscription;
  if (c.overflow) {
    n.close = *c.overflow;
    return n;
  }
  if (c.ended && c.items.empty()) {
    n.close = *c.ended;
    n.normal_close = true;
    return n;
  }
  for (const auto& item : c.items) {
    if (!essential(item.kind)) continue;
    if (now - item.at > limits_.timeout) {
      n.close = "cannot keep up: a " + std::string(api::to_string(item.kind)) + " frame waited more than " +
                std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(limits_.timeout).count()) + " ms";
      return n;
    }
    break;  // the oldest one is the first
  }
  // The queue's front, unless it is a batch still gathering; every decision, for a client that
  // asked, in between, each before what came after it.
  const bool front_ready =
      !c.items.empty() && (!c.items.front().batch || c.items.size() > 1 || c.items.front().sealed ||
                           s.episode_hz <= 0 || now >= batch_due(c));
  if (!c.decisions.empty() && (!front_ready || c.decisions.front().first < c.items.front().seq)) {
    n.frame = std::move(c.decisions.front().second);
    n.kind = api::FrameKind::decision;
    c.decisions.pop_front();
    return n;
  }
  if (front_ready) {
    Item& front = c.items.front();
    if (front.batch) {
      n.batch = std::move(front.batch);  // rendered by the client, outside the lock
      n.batch->labels = labels_;
      c.last_batch = now;
    } else {
      n.frame = std::move(front.text);
    }
    n.kind = front.kind;
    if (essential(front.kind)) {
      c.essential_bytes -= front.bytes;
      --c.essential_frames;
    }
    c.items.pop_front();
    return n;
  }
  // The latest decision and tick, each at most at its rate.
  for (auto [kind, hz, latest, seen, last] :
       {std::tuple{api::FrameKind::decision, s.decision_hz, &decision_, &c.decision_seen, &c.last_decision},
        std::tuple{api::FrameKind::tick, s.tick_hz, &tick_, &c.tick_seen, &c.last_tick}}) {
    if (!s.wants(kind) || hz <= 0 || (kind == api::FrameKind::decision && c.every_decision)) continue;
    if (now < *last + period(hz) || latest->version == *seen) continue;
    *seen = latest->version;
    *last = now;
    n.frame = latest->text;
    n.kind = kind;
    return n;
  }
  return n;
}

}  // namespace sanrl::server
