#include "runtime/app/adaptive.h"

#include "runtime/core/adaptive.h"
#include "runtime/core/adaptive_rule.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <functional>
#include <mutex>
#include <system_error>
#include <thread>
#include <utility>

namespace kiln::app {

namespace {

constexpr uint32_t kMinStep = 8;      ///< fewest samples between two decision points
constexpr uint32_t kStepDivisor = 8;  ///< later steps: an eighth of the samples so far

uint32_t decision_step(uint32_t point) { return std::max(kMinStep, point / kStepDivisor); }

constexpr size_t kBlock = kDecisionBlock; ///< pixels per block of the decision loops
constexpr size_t kBlocksPerThread = 2;  ///< a thread for every 8K pixels, at most one per core

/// Threads kept for the decision loops. Starting a thread per loop cost more than the loop: on
/// the H100's 16-core host a mean-goal decision at 512x512 took 11 ms, 80 thread starts of it.
/// Parked on a condition variable between decisions; joined at exit.
class DecisionThreads {
  public:
    static DecisionThreads& instance() {
        static DecisionThreads pool(std::max(1u, std::thread::hardware_concurrency()) - 1);
        return pool;
    }
    /// Runs work() on the caller and on `helpers` of the pool's threads; returns when all have
    /// returned, rethrowing the first exception.
    void run(size_t helpers, const std::function<void()>& work) {
        helpers = std::min(helpers, threads_.size());
        {
            std::lock_guard<std::mutex> lock(mutex_);
            work_ = &work;
            wanted_ = helpers;
            running_ = helpers;
            ++generation_;
        }
        start_.notify_all();
        std::exception_ptr mine;
        try {
            work();
        } catch (...) {
            mine = std::current_exception();
        }
        std::unique_lock<std::mutex> lock(mutex_);
        done_.wait(lock, [&] { return running_ == 0; });
        work_ = nullptr;
        std::exception_ptr theirs = std::exchange(error_, nullptr);
        lock.unlock();
        if (mine) std::rethrow_exception(mine);
        if (theirs) std::rethrow_exception(theirs);
    }
    ~DecisionThreads() {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            quit_ = true;
        }
        start_.notify_all();
        for (std::thread& t : threads_) t.join();
    }

  private:
    explicit DecisionThreads(unsigned count) {
        for (unsigned i = 0; i < count; ++i) {
            try {
                threads_.emplace_back([this] { park(); });
            } catch (const std::system_error&) { // no memory for a stack: fewer helpers
                break;
            }
        }
    }
    void park() {
        uint64_t seen = 0;
        for (;;) {
            const std::function<void()>* work = nullptr;
            {
                std::unique_lock<std::mutex> lock(mutex_);
                start_.wait(lock, [&] { return quit_ || (generation_ != seen && wanted_ > 0); });
                if (quit_) return;
                seen = generation_;
                --wanted_;
                work = work_;
            }
            try {
                (*work)();
            } catch (...) {
                std::lock_guard<std::mutex> lock(mutex_);
                if (!error_) error_ = std::current_exception();
            }
            std::lock_guard<std::mutex> lock(mutex_);
            if (--running_ == 0) done_.notify_one();
        }
    }
    std::vector<std::thread> threads_;
    std::mutex mutex_;
    std::condition_variable start_, done_;
    const std::function<void()>* work_ = nullptr;
    size_t wanted_ = 0, running_ = 0; ///< helpers still to start, and not yet finished
    uint64_t generation_ = 0;
    bool quit_ = false;
    std::exception_ptr error_;
};

/// Calls body(first, end, block) for the blocks of kBlock pixels of [0, n), on several threads for
/// a large image: a decision then costs a fraction of a GPU pass instead of several passes (the
/// GPU waits for it). The blocks do not depend on the thread count, so sums taken per block and
/// added in block order are the same on every machine (the same decisions on every backend).
template <class Body>
void for_blocks(size_t n, Body&& body) {
    const size_t blocks = (n + kBlock - 1) / kBlock;
    std::atomic<size_t> next{0};
    const std::function<void()> work = [&] {
        for (size_t b = next.fetch_add(1); b < blocks; b = next.fetch_add(1)) body(b * kBlock, std::min(n, (b + 1) * kBlock), b);
    };
    const size_t helpers = blocks / kBlocksPerThread;
    if (helpers == 0) {
        work();
        return;
    }
    DecisionThreads::instance().run(helpers, work);
}

/// Stops every pixel still sampling for which stops(p) holds, at `samples_done`; the count.
template <class Stops>
uint64_t stop_where(std::vector<uint32_t>& stopped_at, uint32_t samples_done, Stops&& stops) {
    std::atomic<uint64_t> stopped{0};
    for_blocks(stopped_at.size(), [&](size_t first, size_t end, size_t) {
        uint64_t n = 0;
        for (size_t p = first; p < end; ++p) {
            if (stopped_at[p] == 0 && stops(p)) {
                stopped_at[p] = samples_done;
                ++n;
            }
        }
        stopped += n;
    });
    return stopped;
}

/// Pixel p's cost per sample (1 without a cost map).
float pixel_cost(const std::vector<float>& cost, size_t p) { return cost.empty() ? 1.0f : cost[p]; }

/// Every pixel's HalfStatistic (runtime/core/adaptive_rule.h).
void half_statistics(const std::vector<float>& sum, const std::vector<float>& odd_sum,
                     const std::vector<uint32_t>& stopped_at, uint32_t samples_done, bool scaled,
                     std::vector<HalfStatistic>& stats) {
    stats.resize(sum.size() / 3);
    const uint32_t* stop = stopped_at.empty() ? nullptr : stopped_at.data();
    for_blocks(stats.size(), [&](size_t first, size_t end, size_t) {
        for (size_t p = first; p < end; ++p) stats[p] = half_statistic(sum.data(), odd_sum.data(), stop, p, samples_done, scaled);
    });
}

/// Every pixel's pooled_ratio_at over `stats`.
void pooled_ratio(uint32_t width, uint32_t height, const std::vector<HalfStatistic>& stats, float floor,
                  std::vector<float>& ratio) {
    ratio.resize(size_t{width} * height);
    for_blocks(ratio.size(), [&](size_t first, size_t end, size_t) {
        for (size_t p = first; p < end; ++p) {
            const auto y = static_cast<uint32_t>(p / width), x = static_cast<uint32_t>(p % width);
            ratio[p] = pooled_ratio_at(width, height, x, y, floor, [&](size_t q) { return stats[q]; });
        }
    });
}

} // namespace

const char* adaptive_goal_name(AdaptiveGoal goal) {
    switch (goal) {
    case AdaptiveGoal::Mean: return "mean";
    case AdaptiveGoal::MeanSamples: return "mean-samples";
    case AdaptiveGoal::Pixel: break;
    }
    return "pixel";
}

bool adaptive_goal_from_name(const std::string& name, AdaptiveGoal& goal) {
    if (name == "mean") {
        goal = AdaptiveGoal::Mean;
    } else if (name == "mean-samples") {
        goal = AdaptiveGoal::MeanSamples;
    } else if (name == "pixel") {
        goal = AdaptiveGoal::Pixel;
    } else {
        return false;
    }
    return true;
}

std::string adaptive_settings_text(double target, uint32_t min_spp, AdaptiveGoal goal) {
    char buf[80];
    const char* suffix = goal == AdaptiveGoal::Mean ? " goal mean-cost" : goal == AdaptiveGoal::MeanSamples ? " goal mean" : "";
    std::snprintf(buf, sizeof(buf), "target %.17g min-spp %u%s", target, min_spp, suffix);
    return buf;
}

uint32_t default_min_spp(uint32_t spp) { return std::min(spp, std::max(16u, spp / 16u)); }

uint32_t next_decision_point(uint32_t min_spp, uint32_t samples_done, uint32_t stride) {
    stride = std::max(stride, 1u);
    uint64_t point = std::max(min_spp, 1u);
    for (uint64_t index = 0; point <= samples_done || index % stride != 0; ++index) {
        if (point >= UINT32_MAX) return UINT32_MAX;
        point += decision_step(static_cast<uint32_t>(point));
    }
    return static_cast<uint32_t>(std::min<uint64_t>(point, UINT32_MAX));
}

bool is_decision_point(uint32_t min_spp, uint32_t samples_done, uint32_t stride) {
    return samples_done != 0 && next_decision_point(min_spp, samples_done - 1, stride) == samples_done;
}

uint32_t decision_stride(uint64_t sampling, uint64_t pixels) {
    uint32_t stride = 1;
    for (uint64_t bound = pixels / 16; stride < 8 && sampling < bound; bound /= 4) stride *= 2;
    return stride;
}

void relative_error_map(uint32_t width, uint32_t height, const std::vector<float>& sum,
                        const std::vector<float>& odd_sum, const std::vector<uint32_t>& stopped_at,
                        uint32_t samples_done, std::vector<float>& error) {
    std::vector<HalfStatistic> stats;
    half_statistics(sum, odd_sum, stopped_at, samples_done, false, stats);
    pooled_ratio(width, height, stats, kDarkFloor, error);
}

void relative_spread_map(uint32_t width, uint32_t height, const std::vector<float>& sum,
                         const std::vector<float>& odd_sum, const std::vector<uint32_t>& stopped_at,
                         uint32_t samples_done, std::vector<float>& spread) {
    std::vector<HalfStatistic> stats;
    half_statistics(sum, odd_sum, stopped_at, samples_done, true, stats);
    pooled_ratio(width, height, stats, kMeanGoalFloor, spread);
}

uint64_t stop_converged_pixels(const std::vector<float>& error, float target, uint32_t samples_done,
                               std::vector<uint32_t>& stopped_at) {
    // NaN (a non-finite sample) compares false and keeps the pixel sampling.
    return stop_where(stopped_at, samples_done, [&](size_t p) { return error[p] <= target; });
}

void cost_map(const std::vector<uint32_t>& cost_sum, const std::vector<uint32_t>& stopped_at,
              uint32_t samples_done, std::vector<float>& cost) {
    const uint32_t* stop = stopped_at.empty() ? nullptr : stopped_at.data();
    cost.resize(cost_sum.size());
    for_blocks(cost.size(), [&](size_t first, size_t end, size_t) {
        for (size_t p = first; p < end; ++p) cost[p] = pixel_cost_per_sample(cost_sum.data(), stop, p, samples_done);
    });
}

double mean_spread_power(const std::vector<float>& spread, const std::vector<float>& cost) {
    // Per block in lanes and a tree, then the blocks in order: the sum the CUDA kernel makes, for
    // any thread count (runtime/core/adaptive_rule.h).
    std::vector<double> sums((spread.size() + kBlock - 1) / kBlock, 0.0);
    std::vector<uint32_t> counts(sums.size(), 0);
    for_blocks(spread.size(), [&](size_t first, size_t end, size_t b) {
        double lanes[kDecisionLanes];
        uint32_t block_count = 0;
        for (uint32_t l = 0; l < kDecisionLanes; ++l) {
            uint32_t n = 0;
            lanes[l] = decision_lane_sum(first, end, l, [&](size_t p, bool& counted) {
                return spread_power_term(spread[p], pixel_cost(cost, p), counted);
            }, n);
            block_count += n;
        }
        sums[b] = decision_tree_sum(lanes);
        counts[b] = block_count;
    });
    return ordered_block_mean(sums.data(), counts.data(), sums.size());
}

uint64_t stop_for_mean_error(const std::vector<float>& spread, float target, uint32_t samples_done,
                             std::vector<uint32_t>& stopped_at, const std::vector<float>& cost) {
    const MeanRuleBounds bounds = mean_rule_bounds(mean_spread_power(spread, cost), target, samples_done);
    return stop_where(stopped_at, samples_done,
                      [&](size_t p) { return mean_rule_stops(spread[p], pixel_cost(cost, p), bounds); });
}

AdaptiveSampler::AdaptiveSampler(double target, uint32_t min_spp, uint32_t width, uint32_t height,
                                 AdaptiveGoal goal)
    : target_(static_cast<float>(target)), min_spp_(min_spp), width_(width), height_(height),
      goal_(goal) {
    if (enabled()) stopped_at_.assign(size_t{width} * height, 0u);
}

uint32_t AdaptiveSampler::stride() const {
    const uint64_t pixels = uint64_t{width_} * height_;
    return decision_stride(pixels - stopped_count_, pixels);
}

uint32_t AdaptiveSampler::clip_pass(uint32_t samples_done, uint32_t end) const {
    return enabled() ? std::min(end, next_decision_point(min_spp_, samples_done, stride())) : end;
}

StopRule AdaptiveSampler::rule() const {
    StopRule r;
    r.kind = goal_ == AdaptiveGoal::Pixel ? StopRuleKind::PixelError : StopRuleKind::MeanError;
    r.target = target_;
    r.cost = goal_ == AdaptiveGoal::Mean;
    return r;
}

Status AdaptiveSampler::after_pass(RenderBackend& backend, uint32_t samples_done) {
    if (!enabled() || !is_decision_point(min_spp_, samples_done, stride())) return Status::success();
    using Clock = std::chrono::steady_clock;
    auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
    ++times_.decisions;
    Clock::time_point t = Clock::now();
    uint64_t stopped = 0;
    bool decided = false;
    KILN_TRY(backend.decide_stops(rule(), samples_done, stopped, decided));
    if (decided) {
        times_.device_s += since(t);
        ++times_.on_device;
        stopped_count_ += stopped;
        words_stale_ = words_stale_ || stopped != 0;
        return Status::success();
    }
    KILN_TRY(sync_stop_words(backend));
    t = Clock::now();
    KILN_TRY(backend.radiance_halves(sum_, odd_));
    if (goal_ == AdaptiveGoal::Mean) KILN_TRY(backend.cost_sums(cost_sums_));
    times_.read_s += since(t);
    t = Clock::now();
    const size_t pixels = size_t{width_} * height_;
    if (sum_.size() != pixels * 3 || odd_.size() != pixels * 3) {
        return Status::error("adaptive sampling: the backend's radiance buffers do not match the image");
    }
    if (goal_ != AdaptiveGoal::Pixel) {
        cost_.clear();
        if (goal_ == AdaptiveGoal::Mean) {
            if (cost_sums_.size() != pixels) {
                return Status::error("adaptive sampling: the backend's cost sums do not match the image");
            }
            cost_map(cost_sums_, stopped_at_, samples_done, cost_);
        }
        relative_spread_map(width_, height_, sum_, odd_, stopped_at_, samples_done, error_);
        stopped = stop_for_mean_error(error_, target_, samples_done, stopped_at_, cost_);
    } else {
        relative_error_map(width_, height_, sum_, odd_, stopped_at_, samples_done, error_);
        stopped = stop_converged_pixels(error_, target_, samples_done, stopped_at_);
    }
    times_.rule_s += since(t);
    stopped_count_ += stopped;
    if (stopped == 0) return Status::success();
    t = Clock::now();
    const Status s = backend.set_stopped(stopped_at_);
    times_.write_s += since(t);
    return s;
}

void AdaptiveSampler::restore(const std::vector<uint32_t>& stopped_at) {
    stopped_at_ = stopped_at;
    stopped_count_ = static_cast<uint64_t>(
        std::count_if(stopped_at_.begin(), stopped_at_.end(), [](uint32_t s) { return s != 0; }));
    words_stale_ = false;
}

bool AdaptiveSampler::all_stopped() const {
    return enabled() && stopped_count_ == uint64_t{width_} * height_;
}

Status AdaptiveSampler::sync_stop_words(const RenderBackend& backend) {
    if (!words_stale_) return Status::success();
    KILN_TRY(backend.stop_words(stopped_at_));
    if (stopped_at_.size() != size_t{width_} * height_) {
        return Status::error("adaptive sampling: the backend's stop words do not match the image");
    }
    words_stale_ = false;
    return Status::success();
}

SppDistribution spp_distribution(const std::vector<uint32_t>& stopped_at, uint64_t pixels,
                                 uint32_t samples_done, uint32_t spp_requested) {
    SppDistribution d;
    if (pixels == 0) return d;
    std::vector<uint32_t> counts(pixels);
    const uint32_t* stop = stopped_at.size() == pixels ? stopped_at.data() : nullptr;
    double total = 0.0;
    uint64_t early = 0;
    for (size_t p = 0; p < pixels; ++p) {
        counts[p] = pixel_sample_count(stop, p, samples_done);
        total += counts[p];
        early += counts[p] < spp_requested ? 1u : 0u;
    }
    std::sort(counts.begin(), counts.end());
    // Quantiles by the nearest rank (the smallest count with at least q of the pixels at or below).
    auto quantile = [&](double q) {
        const auto rank = static_cast<size_t>(std::ceil(q * static_cast<double>(pixels)));
        return static_cast<double>(counts[std::clamp<size_t>(rank, 1, pixels) - 1]);
    };
    d.min = counts.front();
    d.max = counts.back();
    d.mean = total / static_cast<double>(pixels);
    d.median = quantile(0.5);
    d.p90 = quantile(0.9);
    d.stopped_early = static_cast<double>(early) / static_cast<double>(pixels);
    return d;
}

} // namespace kiln::app
