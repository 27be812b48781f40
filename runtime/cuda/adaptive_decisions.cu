#include "runtime/cuda/adaptive_decisions.h"

#include "runtime/cuda/cuda_check.h"

#include <cub/device/device_select.cuh>
#include <thrust/iterator/counting_iterator.h>

#include <string>

namespace kiln::cuda {

namespace {

constexpr uint32_t kThreads = 256;

unsigned blocks_for(size_t n) { return static_cast<unsigned>((n + kThreads - 1) / kThreads); }

/// Every pixel's pooled ratio (relative_error_map, or relative_spread_map when `scaled`) and,
/// with `cost`, its cost per sample (cost_map): the host's maps, pixel by pixel.
__global__ void decision_map_kernel(uint32_t width, uint32_t height, const float* sum, const float* odd_sum,
                                    const uint32_t* stopped, uint32_t samples_done, bool scaled, float floor,
                                    const uint32_t* cost_sum, float* map, float* cost) {
    const size_t p = size_t{blockIdx.x} * blockDim.x + threadIdx.x;
    if (p >= size_t{width} * height) return;
    const auto x = static_cast<uint32_t>(p % width), y = static_cast<uint32_t>(p / width);
    map[p] = pooled_ratio_at(width, height, x, y, floor, [&](size_t q) {
        return half_statistic(sum, odd_sum, stopped, q, samples_done, scaled);
    });
    if (cost != nullptr) cost[p] = pixel_cost_per_sample(cost_sum, stopped, p, samples_done);
}

/// One block of kDecisionLanes threads per kDecisionBlock pixels: the block's sum of the mean
/// goals' terms and how many pixels counted, lane by lane and then the tree of
/// decision_tree_sum, so the host adds the blocks in order to the M' its own rule gets.
__global__ void spread_power_blocks_kernel(size_t pixels, const float* spread, const float* cost, double* sums,
                                           uint32_t* counts) {
    __shared__ double lanes[kDecisionLanes];
    __shared__ uint32_t lane_counts[kDecisionLanes];
    const uint32_t lane = threadIdx.x;
    const size_t first = size_t{blockIdx.x} * kDecisionBlock;
    const size_t end = first + kDecisionBlock < pixels ? first + kDecisionBlock : pixels;
    uint32_t n = 0;
    lanes[lane] = decision_lane_sum(first, end, lane, [&](size_t p, bool& counted) {
        return spread_power_term(spread[p], cost != nullptr ? cost[p] : 1.0f, counted);
    }, n);
    lane_counts[lane] = n;
    __syncthreads();
    for (uint32_t s = kDecisionLanes / 2; s > 0; s /= 2) {
        if (lane < s) {
            lanes[lane] = lanes[lane] + lanes[lane + s];
            lane_counts[lane] += lane_counts[lane + s];
        }
        __syncthreads();
    }
    if (lane == 0) {
        sums[blockIdx.x] = lanes[0];
        counts[blockIdx.x] = lane_counts[0];
    }
}

/// Adds the warp's stopping pixels to `count` once per warp (every lane of the warp calls it).
__device__ void count_stops(bool stops, unsigned long long* count) {
    const unsigned mask = __ballot_sync(0xffffffffu, stops);
    if ((threadIdx.x & 31u) == 0 && mask != 0) atomicAdd(count, static_cast<unsigned long long>(__popc(mask)));
}

/// The pixel goal's rule (stop_converged_pixels): error at most the target. NaN keeps sampling.
__global__ void stop_pixel_error_kernel(size_t pixels, const float* error, float target, uint32_t samples_done,
                                        uint32_t* stopped, unsigned long long* count) {
    const size_t p = size_t{blockIdx.x} * blockDim.x + threadIdx.x;
    const bool stops = p < pixels && stopped[p] == 0 && error[p] <= target;
    if (stops) stopped[p] = samples_done;
    count_stops(stops, count);
}

/// The mean goals' rule (stop_for_mean_error).
__global__ void stop_mean_error_kernel(size_t pixels, const float* spread, const float* cost, MeanRuleBounds bounds,
                                       uint32_t samples_done, uint32_t* stopped, unsigned long long* count) {
    const size_t p = size_t{blockIdx.x} * blockDim.x + threadIdx.x;
    const bool stops = p < pixels && stopped[p] == 0 &&
                       mean_rule_stops(spread[p], cost != nullptr ? cost[p] : 1.0f, bounds);
    if (stops) stopped[p] = samples_done;
    count_stops(stops, count);
}

/// cub::DeviceSelect's predicate: pixel p still takes samples.
struct StillSampling {
    const uint32_t* stopped;
    __device__ bool operator()(uint32_t p) const { return pixel_sampling(stopped, p); }
};

template <class T>
Status allocate(T*& out, size_t count, uint64_t& total) {
    void* p = nullptr;
    const size_t bytes = count * sizeof(T);
    const cudaError_t err = cudaMalloc(&p, bytes == 0 ? 1 : bytes);
    if (err != cudaSuccess) {
        cudaGetLastError();
        return Status::error("CUDA out of memory for adaptive sampling's decisions: " + std::to_string(bytes) +
                             " bytes (" + cudaGetErrorString(err) + ")");
    }
    out = static_cast<T*>(p);
    total += bytes;
    return Status::success();
}

} // namespace

DeviceDecisions::~DeviceDecisions() {
    for (void* p : {static_cast<void*>(map_), static_cast<void*>(cost_), static_cast<void*>(active_),
                    static_cast<void*>(block_sums_), static_cast<void*>(block_counts_), static_cast<void*>(counter_),
                    select_temp_}) {
        if (p != nullptr) cudaFree(p);
    }
}

Status DeviceDecisions::init(uint32_t width, uint32_t height) {
    width_ = width;
    height_ = height;
    pixels_ = size_t{width} * height;
    if (pixels_ > 0xffffffffu) return Status::error("adaptive sampling on CUDA: more than 2^32 pixels");
    blocks_ = (pixels_ + kDecisionBlock - 1) / kDecisionBlock;
    KILN_TRY(allocate(map_, pixels_, allocated_));
    KILN_TRY(allocate(cost_, pixels_, allocated_));
    KILN_TRY(allocate(active_, pixels_, allocated_));
    KILN_TRY(allocate(block_sums_, blocks_, allocated_));
    KILN_TRY(allocate(block_counts_, blocks_, allocated_));
    KILN_TRY(allocate(counter_, 1, allocated_));
    KILN_CUDA_TRY(cub::DeviceSelect::If(nullptr, select_bytes_, thrust::counting_iterator<uint32_t>(0), active_, counter_,
                                        pixels_, StillSampling{nullptr}));
    uint8_t* temp = nullptr;
    KILN_TRY(allocate(temp, select_bytes_, allocated_));
    select_temp_ = temp;
    host_sums_.resize(blocks_);
    host_counts_.resize(blocks_);
    return Status::success();
}

Status DeviceDecisions::decide(const FilmView& film, uint32_t* stopped, const StopRule& rule, uint32_t samples_done,
                               uint64_t& stopped_now) {
    stopped_now = 0;
    if (pixels_ == 0) return Status::success();
    if (film.radiance == nullptr || film.radiance_odd == nullptr || stopped == nullptr ||
        (rule.cost && film.cost_sum == nullptr)) {
        return Status::error("adaptive sampling on CUDA: the film has no adaptive state");
    }
    const bool mean = rule.kind == StopRuleKind::MeanError;
    float* cost = mean && rule.cost ? cost_ : nullptr;
    KILN_CUDA_TRY(cudaMemsetAsync(counter_, 0, sizeof(*counter_)));
    decision_map_kernel<<<blocks_for(pixels_), kThreads>>>(width_, height_, film.radiance, film.radiance_odd, stopped,
                                                           samples_done, mean, mean ? kMeanGoalFloor : kDarkFloor,
                                                           film.cost_sum, map_, cost);
    KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "decision_map_kernel");
    if (mean) {
        static_assert(kDecisionLanes == kThreads, "a lane per thread");
        spread_power_blocks_kernel<<<static_cast<unsigned>(blocks_), kDecisionLanes>>>(pixels_, map_, cost, block_sums_,
                                                                                      block_counts_);
        KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "spread_power_blocks_kernel");
        KILN_CUDA_KERNEL_TRY(cudaMemcpy(host_sums_.data(), block_sums_, blocks_ * sizeof(double), cudaMemcpyDeviceToHost),
                             "decision_map_kernel, spread_power_blocks_kernel");
        KILN_CUDA_TRY(cudaMemcpy(host_counts_.data(), block_counts_, blocks_ * sizeof(uint32_t), cudaMemcpyDeviceToHost));
        const MeanRuleBounds bounds =
            mean_rule_bounds(ordered_block_mean(host_sums_.data(), host_counts_.data(), blocks_), rule.target, samples_done);
        stop_mean_error_kernel<<<blocks_for(pixels_), kThreads>>>(pixels_, map_, cost, bounds, samples_done, stopped,
                                                                  counter_);
        KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "stop_mean_error_kernel");
    } else {
        stop_pixel_error_kernel<<<blocks_for(pixels_), kThreads>>>(pixels_, map_, rule.target, samples_done, stopped,
                                                                   counter_);
        KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "stop_pixel_error_kernel");
    }
    unsigned long long count = 0;
    KILN_CUDA_KERNEL_TRY(cudaMemcpy(&count, counter_, sizeof(count), cudaMemcpyDeviceToHost),
                         mean ? "stop_mean_error_kernel" : "decision_map_kernel, stop_pixel_error_kernel");
    stopped_now = count;
    return Status::success();
}

Status DeviceDecisions::list_sampling(const uint32_t* stopped, uint32_t expected) {
    size_t bytes = select_bytes_;
    KILN_CUDA_TRY(cub::DeviceSelect::If(select_temp_, bytes, thrust::counting_iterator<uint32_t>(0), active_, counter_,
                                        pixels_, StillSampling{stopped}));
    unsigned long long count = 0;
    KILN_CUDA_KERNEL_TRY(cudaMemcpy(&count, counter_, sizeof(count), cudaMemcpyDeviceToHost), "cub::DeviceSelect::If");
    if (count != expected) {
        return Status::error("adaptive sampling on CUDA: " + std::to_string(count) + " pixels still sampling, " +
                             std::to_string(expected) + " expected");
    }
    return Status::success();
}

} // namespace kiln::cuda
