#include "compiler/bvh_task_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <functional>
#include <new>

namespace kiln::compiler {
namespace {

/// A binary tree of tasks of the given depth: 2^(depth+1) - 1 tasks in all.
void push_tree(TaskQueue& q, std::atomic<int>& ran, int depth, const std::function<void(int)>& visit) {
    q.push([&q, &ran, depth, &visit] {
        visit(depth);
        ran.fetch_add(1);
        if (depth > 0) {
            push_tree(q, ran, depth - 1, visit);
            push_tree(q, ran, depth - 1, visit);
        }
    });
}

TEST(TaskQueue, RunsEveryTaskPushedWhileRunning) {
    for (uint32_t threads : {1u, 2u, 4u}) {
        TaskQueue q;
        std::atomic<int> ran{0};
        push_tree(q, ran, 9, [](int) {});
        q.run(threads);
        EXPECT_EQ(ran.load(), 1023) << threads << " threads";
    }
}

TEST(TaskQueue, ThrowingTaskEndsTheRunWithItsException) {
    for (uint32_t threads : {1u, 2u, 4u}) {
        TaskQueue q;
        std::atomic<int> ran{0};
        std::atomic<bool> thrown{false};
        push_tree(q, ran, 12, [&](int depth) {
            if (depth == 6 && !thrown.exchange(true)) throw std::bad_alloc();
        });
        EXPECT_THROW(q.run(threads), std::bad_alloc) << threads << " threads"; // returns: no hang
        EXPECT_LT(ran.load(), 8191) << "queued tasks are cancelled";
    }
}

TEST(ParallelChunks, EveryChunkOnceAndExceptionsReachTheCaller) {
    std::atomic<int> sum{0};
    parallel_chunks(3, 100, [&](uint32_t c) { sum.fetch_add(static_cast<int>(c)); });
    EXPECT_EQ(sum.load(), 4950);
    EXPECT_THROW(parallel_chunks(2, 10, [](uint32_t c) {
                     if (c == 7) throw std::bad_alloc();
                 }),
                 std::bad_alloc);
}

} // namespace
} // namespace kiln::compiler
