#pragma once
/// \file
/// A minimal work queue for task-parallel tree builds: tasks may push more tasks; run() returns
/// when every task, including those pushed while running, has finished.

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace kiln::compiler {

class TaskQueue {
  public:
    /// Queues a task; callable from inside a running task.
    void push(std::function<void()> task) {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            tasks_.push_back(std::move(task));
            ++pending_;
        }
        wake_.notify_one();
    }

    /// Runs the queue on `threads` threads (the caller's included) until it drains.
    void run(uint32_t threads) {
        std::vector<std::thread> workers;
        for (uint32_t i = 1; i < threads; ++i) workers.emplace_back([this] { work(); });
        work();
        for (std::thread& w : workers) w.join();
    }

  private:
    void work() {
        std::unique_lock<std::mutex> lock(mutex_);
        for (;;) {
            wake_.wait(lock, [this] { return !tasks_.empty() || pending_ == 0; });
            if (tasks_.empty()) return; // pending_ == 0: everything finished
            std::function<void()> task = std::move(tasks_.front());
            tasks_.pop_front();
            lock.unlock();
            task();
            lock.lock();
            if (--pending_ == 0) wake_.notify_all();
        }
    }

    std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<std::function<void()>> tasks_;
    uint64_t pending_ = 0; ///< queued + running tasks
};

/// Runs fn(c) for every chunk c in [0, chunks) on up to `threads` threads (the caller's included).
/// Which thread runs which chunk varies; callers keep results per chunk and combine them in chunk
/// order, so the outcome never depends on the thread count.
template <class F> void parallel_chunks(uint32_t threads, uint32_t chunks, const F& fn) {
    const uint32_t n = std::min(threads, chunks);
    if (n <= 1) {
        for (uint32_t c = 0; c < chunks; ++c) fn(c);
        return;
    }
    std::atomic<uint32_t> next{0};
    auto work = [&] {
        for (uint32_t c = next.fetch_add(1); c < chunks; c = next.fetch_add(1)) fn(c);
    };
    std::vector<std::thread> workers;
    for (uint32_t i = 1; i < n; ++i) workers.emplace_back(work);
    work();
    for (std::thread& w : workers) w.join();
}

} // namespace kiln::compiler
