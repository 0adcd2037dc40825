#pragma once
// Group commit: writers of concurrent changes queue them; the first one finding no leader
// becomes it, writes every change queued so far in one transaction, and wakes the others.
// Concurrent changes then cost one commit, not one each. Both stores' priority changes use it.
#include <condition_variable>
#include <exception>
#include <mutex>
#include <utility>
#include <vector>

namespace sanrl::storage {

template <class Change>
class GroupCommit {
 public:
  // Returns once `change` is committed, with the others of its batch; rethrows the batch's
  // error. write_batch(const std::vector<const Change*>&) writes a batch in one transaction.
  template <class WriteBatch>
  void commit(Change change, WriteBatch&& write_batch) {
    Pending mine{std::move(change), false, nullptr};
    std::unique_lock queue(mutex_);
    queue_.push_back(&mine);
    while (!mine.done) {
      if (leader_) {
        done_.wait(queue);
        continue;
      }
      leader_ = true;
      const auto batch = std::exchange(queue_, {});
      queue.unlock();
      std::exception_ptr error;
      try {
        std::vector<const Change*> changes;
        changes.reserve(batch.size());
        for (const auto* p : batch) changes.push_back(&p->change);
        write_batch(changes);
      } catch (...) {
        error = std::current_exception();  // every change of the batch fails with it
      }
      queue.lock();
      for (auto* p : batch) {
        p->error = error;
        p->done = true;
      }
      leader_ = false;
      done_.notify_all();
    }
    if (mine.error) std::rethrow_exception(mine.error);
  }

 private:
  struct Pending {
    Change change;
    bool done = false;
    std::exception_ptr error;
  };
  std::mutex mutex_;  // taken before a store's own mutex, never after it
  std::condition_variable done_;
  std::vector<Pending*> queue_;
  bool leader_ = false;
};

}  // namespace sanrl::storage
