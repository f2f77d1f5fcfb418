#pragma once
// Plain std::thread workers behind the ParallelFor interface, for builds where oneTBB's own
// threads are unwanted: under ThreadSanitizer (Debian's oneTBB is not instrumented, so TSan
// could not see through it) World::setThreads uses this pool instead of a task arena.
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

#include "crease/parallel.hpp"

namespace crease {

class ThreadPool {
 public:
  explicit ThreadPool(int threads) {  // threads - 1 workers: the calling thread is the last
    for (int k = 1; k < threads; ++k) workers_.emplace_back([this] { work(); });
  }
  ~ThreadPool() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (std::thread& t : workers_) t.join();
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  ParallelFor parallelFor() { return {&ThreadPool::run, this}; }

 private:
  static void run(void* self, size_t count, size_t block, ParallelFor::Body body, void* context) {
    auto& pool = *static_cast<ThreadPool*>(self);
    {
      std::lock_guard lock(pool.mutex_);
      pool.body_ = body, pool.context_ = context, pool.count_ = count, pool.block_ = block;
      pool.next_ = 0;
      pool.busy_ = int(pool.workers_.size());
      ++pool.generation_;
    }
    pool.wake_.notify_all();
    pool.take();
    std::unique_lock lock(pool.mutex_);
    pool.done_.wait(lock, [&] { return pool.busy_ == 0; });
  }
  // Runs blocks of the current job until none is left.
  void take() {
    for (size_t b; (b = next_.fetch_add(1)) * block_ < count_;) body_(context_, b * block_, std::min(count_, (b + 1) * block_));
  }
  void work() {
    uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
      }
      take();
      {
        std::lock_guard lock(mutex_);
        --busy_;
      }
      done_.notify_one();
    }
  }

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  ParallelFor::Body body_ = nullptr;
  void* context_ = nullptr;
  size_t count_ = 0, block_ = 1;
  std::atomic<size_t> next_{0};
  int busy_ = 0;
  uint64_t generation_ = 0;
  bool stop_ = false;
};

}  // namespace crease
