#pragma once
// The threads that answer the requests whose work grows with an agent's network
// (api::is_computed: GET /policy makes a decision in every state), off the network threads:
// those keep serving health probes, streams and every other request meanwhile. Bounded: with
// --max-policies requests taken and not yet answered, the next is answered 503 at once, so that
// clients that give up and ask again cannot pile work up without end.
#include <atomic>
#include <functional>
#include <memory>

#include "server/net.hpp"

namespace sanrl::server {

class ComputePool {
 public:
  // A request taken, held until its answer is written or its connection is gone (which may be
  // after the pool, when the network threads' queue is destroyed: it shares the count).
  class Ticket {
   public:
    explicit Ticket(std::shared_ptr<std::atomic<int>> taken) : taken_(std::move(taken)) {}
    ~Ticket() { taken_->fetch_sub(1); }
    Ticket(const Ticket&) = delete;
    Ticket& operator=(const Ticket&) = delete;

   private:
    std::shared_ptr<std::atomic<int>> taken_;
  };

  ComputePool(unsigned threads, int max_taken) : pool_(threads), max_taken_(max_taken) {}

  // Null when max_taken are taken already.
  std::shared_ptr<Ticket> take() {
    if (taken_->fetch_add(1) >= max_taken_) {
      taken_->fetch_sub(1);
      return nullptr;
    }
    return std::make_shared<Ticket>(taken_);
  }
  void post(std::function<void()> job) { net::post(pool_, std::move(job)); }
  // Requests taken and not yet answered: a shutdown waits for them (each sees the host stopping
  // and answers 503 between two states).
  [[nodiscard]] int taken() const { return taken_->load(); }
  [[nodiscard]] int max_taken() const { return max_taken_; }
  void join() { pool_.join(); }

 private:
  net::thread_pool pool_;
  int max_taken_;
  std::shared_ptr<std::atomic<int>> taken_ = std::make_shared<std::atomic<int>>(0);
};

}  // namespace sanrl::server
