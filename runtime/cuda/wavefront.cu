#include "runtime/cuda/wavefront.h"

#include "runtime/core/surface.h"
#include "runtime/cuda/cuda_check.h"
#include "runtime/cuda/trace_device.cuh"

#include <cub/device/device_radix_sort.cuh>
#include <cub/device/device_select.cuh>

#include <algorithm>

namespace kiln::cuda {

namespace {

constexpr uint32_t kBlock = 128;
constexpr uint32_t kMissKey = 0xffffffffu;

uint32_t blocks_for(uint64_t n) { return static_cast<uint32_t>((n + kBlock - 1) / kBlock); }

/// Path i of a wave is sample (first + i / pixels) of pixel (i % pixels). A pixel that adaptive
/// sampling stopped (`stopped_at`) gets an ended path: no ray is traced for it and compaction
/// drops it after the first bounce.
__global__ void generate_kernel(Camera camera, RenderSettings settings, uint32_t pixels,
                                uint32_t first, uint32_t count, const uint32_t* stopped_at,
                                PathState* states, PixelSample* firsts, uint32_t* queue) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= count) return;
    const uint32_t p = i % pixels;
    states[i] = path_begin(camera, settings, p % settings.width, p / settings.width, first + i / pixels);
    if (!pixel_sampling(stopped_at, p)) states[i].flags &= ~kPathActive;
    if (firsts != nullptr) firsts[i] = PixelSample{};
    queue[i] = i;
}

/// Adds one ray per active path to the block's count, then one atomic per block.
__device__ void count_rays(bool active, unsigned long long* rays) {
    __shared__ unsigned int block_rays;
    if (threadIdx.x == 0) block_rays = 0;
    __syncthreads();
    if (active) atomicAdd(&block_rays, 1u);
    __syncthreads();
    if (threadIdx.x == 0 && block_rays != 0) atomicAdd(rays, static_cast<unsigned long long>(block_rays));
}

/// Closest hit of every queued path; on the camera bounce also the first-hit channels. With
/// sorting, writes each queue entry's key: the material index, with its class (type) above it when
/// `class_keys` (so a sort groups classes and, within one, materials); misses last.
__global__ void intersect_kernel(SceneView scene, const PathState* states, const uint32_t* queue,
                                 uint32_t n, Hit* hits, PixelSample* firsts, bool first_bounce,
                                 uint32_t* keys, bool class_keys, uint32_t material_bits,
                                 unsigned long long* rays) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    bool active = false;
    if (i < n) {
        const uint32_t idx = queue[i];
        const PathState& st = states[idx];
        active = st.active();
        uint32_t key = kMissKey;
        if (active) {
            TraversalStats stats;
            Hit hit;
            const bool found = path_intersect(scene, st, hit, firsts != nullptr && first_bounce ? &stats : nullptr);
            hits[idx] = hit;
            if (found) {
                const uint32_t material = hit_material(scene, hit);
                key = class_keys ? (scene.materials[material].type << material_bits) | material : material;
            }
            if (firsts != nullptr && first_bounce) {
                PixelSample& f = firsts[idx];
                f.bvh_nodes = static_cast<float>(stats.nodes_visited);
                if (found) {
                    const SurfacePoint sp = surface_point(scene, st.ray, hit);
                    write_first_hit_aovs(st.ray, hit.t, sp, shading_point(scene, st, sp), f);
                }
            }
        }
        if (keys != nullptr) keys[i] = key;
    }
    count_rays(active, rays);
}

/// Closest hit of every queued path with the dedicated traversal of the scene's layout (no
/// statistics, no AOVs: intersect_kernel does the instrumented camera bounce).
template <TraceLayout kLayout, uint32_t kStack>
__global__ void __launch_bounds__(kTraceBlock, kTraceMinBlocks)
    trace_queue_kernel(SceneView scene, const PathState* states, const uint32_t* queue, uint32_t n, Hit* hits,
                       unsigned long long* rays) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    bool active = false;
    if (i < n) {
        const uint32_t idx = queue[i];
        active = states[idx].active();
        if (active) {
            Hit hit;
            trace_closest_query<kLayout, kStack>(scene, states[idx].ray, hit);
            hits[idx] = hit;
        }
    }
    count_rays(active, rays);
}

void launch_trace_queue(const SceneView& scene, const PathState* states, const uint32_t* queue, uint32_t n,
                        Hit* hits, unsigned long long* rays) {
    const uint32_t blocks = blocks_for(n);
    switch (scene_layout(scene)) {
    case TraceLayout::Trace:
        if (short_trace_stack(scene)) {
            trace_queue_kernel<TraceLayout::Trace, kTraceShortStack><<<blocks, kBlock>>>(scene, states, queue, n, hits, rays);
        } else {
            trace_queue_kernel<TraceLayout::Trace, kTraceLongStack><<<blocks, kBlock>>>(scene, states, queue, n, hits, rays);
        }
        break;
    case TraceLayout::Wide:
        trace_queue_kernel<TraceLayout::Wide, kTraceShortStack><<<blocks, kBlock>>>(scene, states, queue, n, hits, rays);
        break;
    case TraceLayout::Reference:
        trace_queue_kernel<TraceLayout::Reference, kTraceShortStack><<<blocks, kBlock>>>(scene, states, queue, n, hits, rays);
        break;
    }
}

/// Sort keys of the queue after trace_queue_kernel (what intersect_kernel writes with its hits).
__global__ void hit_keys_kernel(SceneView scene, const PathState* states, const uint32_t* queue, uint32_t n,
                                const Hit* hits, uint32_t* keys, bool class_keys, uint32_t material_bits) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    const uint32_t idx = queue[i];
    uint32_t key = kMissKey;
    if (states[idx].active() && hits[idx].valid()) {
        const uint32_t material = hit_material(scene, hits[idx]);
        key = class_keys ? (scene.materials[material].type << material_bits) | material : material;
    }
    keys[i] = key;
}

/// Shading of every queued path: emission, depth limit, roulette, BSDF sample, next ray. kType is
/// the material class of every hit in the queue (sorted wavefront), or kAnyMaterialType.
template <int kType>
__global__ void shade_kernel(SceneView scene, RenderSettings settings, PathState* states,
                             const uint32_t* queue, uint32_t n, const Hit* hits) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    const uint32_t idx = queue[i];
    PathState st = states[idx];
    if (!st.active()) return;
    const Hit hit = hits[idx];
    if (hit.valid()) {
        path_shade<kType>(scene, settings, st, surface_point(scene, st.ray, hit));
    } else {
        path_miss(scene, settings, st);
    }
    states[idx] = st;
}

/// Queue entries per material class after sorting (classes 0..5, then misses in slot 6).
__global__ void class_count_kernel(const uint32_t* keys, uint32_t n, uint32_t material_bits, uint32_t* counts) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) return;
    const uint32_t key = keys[i];
    const uint32_t cls = key == kMissKey ? format::kMaterialTypeCount : key >> material_bits;
    atomicAdd(&counts[cls < format::kMaterialTypeCount ? cls : format::kMaterialTypeCount], 1u);
}

template <int kType>
void launch_shade(const SceneView& scene, const RenderSettings& settings, PathState* states,
                  const uint32_t* queue, uint32_t n, const Hit* hits) {
    if (n > 0) shade_kernel<kType><<<blocks_for(n), kBlock>>>(scene, settings, states, queue, n, hits);
}

/// Counts the queued paths still active (the loop's end test when compaction is off).
__global__ void count_active_kernel(const PathState* states, const uint32_t* queue, uint32_t n,
                                    uint32_t* active) {
    const uint32_t i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i < n && states[queue[i]].active()) atomicAdd(active, 1u);
}

/// Adds every path of the wave to its pixel, sample indices in order (as the CPU backend does).
__global__ void accumulate_kernel(const PathState* states, const PixelSample* firsts,
                                  uint32_t pixels, uint32_t first, uint32_t samples, FilmView film) {
    const uint32_t p = blockIdx.x * blockDim.x + threadIdx.x;
    if (p >= pixels) return;
    for (uint32_t k = 0; k < samples; ++k) {
        const uint32_t idx = k * pixels + p;
        PixelSample r = firsts != nullptr ? firsts[idx] : PixelSample{};
        r.radiance = states[idx].radiance;
        r.path_depth = states[idx].depth; // what film_add's cost units are counted from
        r.path_flags = states[idx].flags;
        film_add(film, p, r, first + k);
    }
}

/// CUB select predicate: the path behind a queue entry is still active.
struct IsActive {
    const PathState* states;
    __device__ bool operator()(uint32_t idx) const { return states[idx].active(); }
};

} // namespace

Wavefront::~Wavefront() {
    for (int i = 0; i < allocation_count_; ++i) cudaFree(allocations_[i]);
    for (cudaEvent_t e : events_) {
        if (e != nullptr) cudaEventDestroy(e);
    }
}

Status Wavefront::allocate(void** p, size_t bytes) {
    *p = nullptr;
    const cudaError_t err = cudaMalloc(p, bytes == 0 ? 1 : bytes);
    if (err != cudaSuccess) {
        cudaGetLastError();
        size_t free_bytes = 0, total = 0;
        cudaMemGetInfo(&free_bytes, &total);
        return Status::error("CUDA out of memory for the wavefront queues: needed " + std::to_string(bytes) +
                             " bytes, " + std::to_string(free_bytes) + " free of " + std::to_string(total));
    }
    allocations_[allocation_count_++] = *p;
    queue_bytes_ += bytes;
    return Status::success();
}

Status Wavefront::init(const SceneView& device_scene, const RenderSettings& settings, const Camera& camera,
                       const FilmView& film, bool first_hit_channels, bool sort, bool per_class, bool compact,
                       size_t free_bytes_budget, uint32_t max_samples_per_wave) {
    scene_ = device_scene;
    settings_ = settings;
    camera_ = camera;
    film_ = film;
    first_hit_channels_ = first_hit_channels;
    sort_ = sort;
    per_class_ = sort && per_class;
    compact_ = compact;
    pixels_ = settings.width * settings.height;

    // Device bytes per path: state, hit, first-hit channels, two queues, two sort keys, plus CUB's
    // temporary storage (bounded below by the sort's double buffers).
    const size_t per_path = sizeof(PathState) + sizeof(Hit) + (first_hit_channels ? sizeof(PixelSample) : 0) +
                            4 * sizeof(uint32_t) + 16;
    const uint64_t fit = free_bytes_budget / per_path;
    samples_per_wave_ = static_cast<uint32_t>(std::clamp<uint64_t>(fit / pixels_, 1, std::max(1u, max_samples_per_wave)));
    capacity_ = uint64_t{pixels_} * samples_per_wave_;
    if (capacity_ > 0xffffffffull / 2) return Status::error("CUDA wavefront: image too large for 32-bit path indices");

    void* p = nullptr;
    KILN_TRY(allocate(&p, capacity_ * sizeof(PathState)));
    states_ = static_cast<PathState*>(p);
    KILN_TRY(allocate(&p, capacity_ * sizeof(Hit)));
    hits_ = static_cast<Hit*>(p);
    if (first_hit_channels) {
        KILN_TRY(allocate(&p, capacity_ * sizeof(PixelSample)));
        firsts_ = static_cast<PixelSample*>(p);
    }
    for (int b = 0; b < 2; ++b) {
        KILN_TRY(allocate(&p, capacity_ * sizeof(uint32_t)));
        queue_[b] = static_cast<uint32_t*>(p);
        KILN_TRY(allocate(&p, capacity_ * sizeof(uint32_t)));
        keys_[b] = static_cast<uint32_t*>(p);
    }
    KILN_TRY(allocate(&p, sizeof(uint32_t)));
    counter_ = static_cast<uint32_t*>(p);
    KILN_TRY(allocate(&p, (format::kMaterialTypeCount + 1) * sizeof(uint32_t)));
    class_counts_ = static_cast<uint32_t*>(p);
    KILN_TRY(allocate(&p, sizeof(unsigned long long)));
    ray_counter_ = static_cast<unsigned long long*>(p);
    KILN_CUDA_TRY(cudaMemset(ray_counter_, 0, sizeof(unsigned long long)));

    // Keys: 3 bits of material class above enough bits for every material index (+ the miss key).
    material_bits_ = 1;
    while (material_bits_ < 28 && (1ull << material_bits_) <= scene_.material_count) ++material_bits_;
    key_bits_ = per_class_ ? material_bits_ + 3 : material_bits_;
    const int n = static_cast<int>(capacity_);
    size_t sort_bytes = 0, select_bytes = 0;
    KILN_CUDA_TRY(cub::DeviceRadixSort::SortPairs(nullptr, sort_bytes, keys_[0], keys_[1], queue_[0], queue_[1], n));
    KILN_CUDA_TRY(cub::DeviceSelect::If(nullptr, select_bytes, queue_[0], queue_[1], counter_, n, IsActive{states_}));
    cub_temp_bytes_ = std::max(sort_bytes, select_bytes);
    KILN_TRY(allocate(&cub_temp_, cub_temp_bytes_));
    for (cudaEvent_t& e : events_) KILN_CUDA_TRY(cudaEventCreate(&e));
    return Status::success();
}

namespace {

/// Times one stage with a pair of events; the milliseconds are added once the stage finished.
struct StageTimer {
    cudaEvent_t begin, end;
    double* total;
    const char* stage; ///< names the kernels of the stage in error messages
    Status start() {
        KILN_CUDA_TRY(cudaEventRecord(begin));
        return Status::success();
    }
    Status stop() {
        KILN_CUDA_TRY(cudaEventRecord(end));
        KILN_CUDA_KERNEL_TRY(cudaEventSynchronize(end), stage);
        float ms = 0.0f;
        KILN_CUDA_TRY(cudaEventElapsedTime(&ms, begin, end));
        *total += static_cast<double>(ms);
        return Status::success();
    }
};

} // namespace

Status Wavefront::wave(uint32_t first, uint32_t samples) {
    const uint32_t count = pixels_ * samples;
    auto timer = [&](double& total, const char* stage) { return StageTimer{events_[0], events_[1], &total, stage}; };

    StageTimer t = timer(times_.generate_ms, "generate_kernel");
    KILN_TRY(t.start());
    generate_kernel<<<blocks_for(count), kBlock>>>(camera_, settings_, pixels_, first, count, film_.stopped_at,
                                                   states_, firsts_, queue_[0]);
    KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "generate_kernel");
    KILN_TRY(t.stop());

    uint32_t n = count;
    int cur = 0;
    for (uint32_t bounce = 0; n > 0 && bounce < settings_.max_depth; ++bounce) {
        t = timer(times_.intersect_ms, "intersect_kernel");
        KILN_TRY(t.start());
        if (firsts_ != nullptr && bounce == 0) { // the camera bounce with first-hit channels: instrumented
            intersect_kernel<<<blocks_for(n), kBlock>>>(scene_, states_, queue_[cur], n, hits_, firsts_, true,
                                                        sort_ ? keys_[0] : nullptr, per_class_, material_bits_,
                                                        ray_counter_);
            KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "intersect_kernel");
        } else {
            launch_trace_queue(scene_, states_, queue_[cur], n, hits_, ray_counter_);
            KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "trace_queue_kernel");
            if (sort_) {
                hit_keys_kernel<<<blocks_for(n), kBlock>>>(scene_, states_, queue_[cur], n, hits_, keys_[0], per_class_,
                                                           material_bits_);
                KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "hit_keys_kernel");
            }
        }
        KILN_TRY(t.stop());

        if (sort_) {
            t = timer(times_.sort_ms, "sort (cub::DeviceRadixSort, class_count_kernel)");
            KILN_TRY(t.start());
            size_t bytes = cub_temp_bytes_;
            // The miss key sorts last whatever the bit count: it is all ones in the low bits too.
            KILN_CUDA_TRY(cub::DeviceRadixSort::SortPairs(cub_temp_, bytes, keys_[0], keys_[1], queue_[cur],
                                                          queue_[cur ^ 1], static_cast<int>(n), 0,
                                                          static_cast<int>(key_bits_)));
            cur ^= 1;
            if (per_class_) { // segment sizes per material class, for one kernel per class
                KILN_CUDA_TRY(cudaMemset(class_counts_, 0, (format::kMaterialTypeCount + 1) * sizeof(uint32_t)));
                class_count_kernel<<<blocks_for(n), kBlock>>>(keys_[1], n, material_bits_, class_counts_);
                KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "class_count_kernel");
                KILN_CUDA_TRY(cudaMemcpy(class_sizes_, class_counts_, sizeof(class_sizes_), cudaMemcpyDeviceToHost));
            }
            KILN_TRY(t.stop());
        }

        t = timer(times_.shade_ms, "shade_kernel");
        KILN_TRY(t.start());
        if (sort_ && per_class_) {
            // One kernel per material class, each compiled for that class's BSDF alone; the misses
            // (sorted last) go through the generic kernel.
            const uint32_t* q = queue_[cur];
            uint32_t offset = 0;
            using T = format::MaterialType;
            const auto segment = [&](uint32_t cls) {
                const uint32_t* begin = q + offset;
                offset += class_sizes_[cls];
                return begin;
            };
            launch_shade<int(T::Diffuse)>(scene_, settings_, states_, segment(0), class_sizes_[0], hits_);
            launch_shade<int(T::Emitting)>(scene_, settings_, states_, segment(1), class_sizes_[1], hits_);
            launch_shade<int(T::Specular)>(scene_, settings_, states_, segment(2), class_sizes_[2], hits_);
            launch_shade<int(T::Transmissive)>(scene_, settings_, states_, segment(3), class_sizes_[3], hits_);
            launch_shade<int(T::Dielectric)>(scene_, settings_, states_, segment(4), class_sizes_[4], hits_);
            launch_shade<int(T::Pbr)>(scene_, settings_, states_, segment(5), class_sizes_[5], hits_);
            launch_shade<kAnyMaterialType>(scene_, settings_, states_, segment(6), class_sizes_[6], hits_);
        } else {
            launch_shade<kAnyMaterialType>(scene_, settings_, states_, queue_[cur], n, hits_);
        }
        KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "shade_kernel");
        KILN_TRY(t.stop());

        t = timer(times_.compact_ms, "compact (cub::DeviceSelect, count_active_kernel)");
        KILN_TRY(t.start());
        uint32_t left = 0;
        if (compact_) {
            size_t bytes = cub_temp_bytes_;
            KILN_CUDA_TRY(cub::DeviceSelect::If(cub_temp_, bytes, queue_[cur], queue_[cur ^ 1], counter_,
                                                static_cast<int>(n), IsActive{states_}));
            cur ^= 1;
            KILN_CUDA_TRY(cudaMemcpy(&left, counter_, sizeof(left), cudaMemcpyDeviceToHost));
            n = left;
        } else {
            KILN_CUDA_TRY(cudaMemset(counter_, 0, sizeof(uint32_t)));
            count_active_kernel<<<blocks_for(n), kBlock>>>(states_, queue_[cur], n, counter_);
            KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "count_active_kernel");
            KILN_CUDA_TRY(cudaMemcpy(&left, counter_, sizeof(left), cudaMemcpyDeviceToHost));
            if (left == 0) n = 0; // every path ended; otherwise keep the whole queue
        }
        KILN_TRY(t.stop());
    }

    t = timer(times_.accumulate_ms, "accumulate_kernel");
    KILN_TRY(t.start());
    accumulate_kernel<<<blocks_for(pixels_), kBlock>>>(states_, firsts_, pixels_, first, samples, film_);
    KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "accumulate_kernel");
    KILN_TRY(t.stop());
    return Status::success();
}

Status Wavefront::render(uint32_t first, uint32_t end) {
    for (uint32_t s = first; s < end;) {
        const uint32_t samples = std::min(samples_per_wave_, end - s);
        KILN_TRY(wave(s, samples));
        s += samples;
    }
    unsigned long long rays = 0;
    KILN_CUDA_TRY(cudaMemcpy(&rays, ray_counter_, sizeof(rays), cudaMemcpyDeviceToHost));
    rays_ = rays;
    return Status::success();
}

} // namespace kiln::cuda
