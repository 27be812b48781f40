#pragma once
/// \file
/// A minimal work queue for task-parallel tree builds: tasks may push more tasks; run() returns
/// when every task, including those pushed while running, has finished. A task may take the index
/// of the worker thread that runs it (0 .. threads - 1; one task at a time per worker), for
/// per-thread state. A task that throws
/// (std::bad_alloc under kiln-compile --max-memory) cancels the queued tasks, and run() rethrows
/// it once every thread has stopped: no hang, no std::terminate.

#include "format/parallel.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>

namespace kiln::compiler {

class TaskQueue {
  public:
    /// Queues a task; callable from inside a running task. Dropped once a task has failed.
    void push(std::function<void()> task) {
        push([t = std::move(task)](uint32_t) { t(); });
    }
    /// Queues a task that is told which worker runs it.
    void push(std::function<void(uint32_t worker)> task) {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            if (error_) return;
            tasks_.push_back(std::move(task));
            ++pending_;
        }
        wake_.notify_one();
    }

    /// Runs the queue on `threads` threads (the caller's included) until it drains.
    void run(uint32_t threads) {
        format::run_on_threads(std::max(threads, 1u), [this](uint32_t worker) { work(worker); });
        if (error_) std::rethrow_exception(error_);
    }

  private:
    void work(uint32_t worker) {
        std::unique_lock<std::mutex> lock(mutex_);
        for (;;) {
            wake_.wait(lock, [this] { return !tasks_.empty() || pending_ == 0; });
            if (tasks_.empty()) return; // pending_ == 0: everything finished
            std::function<void(uint32_t)> task = std::move(tasks_.front());
            tasks_.pop_front();
            lock.unlock();
            std::exception_ptr failure;
            try {
                task(worker);
            } catch (...) {
                failure = std::current_exception();
            }
            lock.lock();
            if (failure) {
                if (!error_) error_ = failure;
                pending_ -= tasks_.size(); // cancelled, never run
                tasks_.clear();
            }
            if (--pending_ == 0) wake_.notify_all();
        }
    }

    std::mutex mutex_;
    std::condition_variable wake_;
    std::deque<std::function<void(uint32_t)>> tasks_;
    uint64_t pending_ = 0; ///< queued + running tasks
    std::exception_ptr error_; ///< the first task's exception, rethrown by run()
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
    format::run_on_threads(n, [&](uint32_t) {
        for (uint32_t c = next.fetch_add(1); c < chunks; c = next.fetch_add(1)) fn(c);
    });
}

} // namespace kiln::compiler
