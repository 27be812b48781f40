#include "format/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <new>
#include <stdexcept>
#include <vector>

namespace kiln::format {
namespace {

TEST(RunOnThreads, EveryPartRunsExactlyOnce) {
    for (uint32_t count : {0u, 1u, 2u, 7u}) {
        std::vector<std::atomic<int>> runs(count);
        run_on_threads(count, [&](uint32_t i) { runs[i].fetch_add(1); });
        for (uint32_t i = 0; i < count; ++i) EXPECT_EQ(runs[i].load(), 1) << "part " << i << " of " << count;
    }
}

TEST(RunOnThreads, WorkerExceptionReachesTheCallerAfterEveryPartFinished) {
    std::atomic<int> finished{0};
    auto body = [&](uint32_t i) {
        if (i == 2) throw std::bad_alloc();
        finished.fetch_add(1);
    };
    EXPECT_THROW(run_on_threads(4, body), std::bad_alloc);
    EXPECT_EQ(finished.load(), 3); // the other parts were not abandoned
}

TEST(RunOnThreads, LowestPartsExceptionWins) {
    try {
        run_on_threads(3, [](uint32_t i) {
            if (i == 1) throw std::runtime_error("one");
            if (i == 2) throw std::runtime_error("two");
        });
        FAIL() << "no exception";
    } catch (const std::runtime_error& e) {
        EXPECT_STREQ(e.what(), "one");
    }
}

} // namespace
} // namespace kiln::format
