#include "runtime/cuda/cuda_renderer.h"

#include "runtime/core/film.h"
#include "runtime/cuda/adaptive_decisions.h"
#include "runtime/cuda/cuda_check.h"
#include "runtime/cuda/cuda_textures.h"
#include "runtime/cuda/wavefront.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <system_error>
#include <thread>

namespace kiln::cuda {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

/// One thread per pixel: samples [first, end) in index order, added to the film like the CPU does.
__global__ void render_kernel(SceneView scene, Camera camera, RenderSettings settings, FilmView film,
                              uint32_t first, uint32_t end, unsigned long long* rays) {
    const uint32_t x = blockIdx.x * blockDim.x + threadIdx.x;
    const uint32_t y = blockIdx.y * blockDim.y + threadIdx.y;
    if (x >= settings.width || y >= settings.height) return;
    const size_t p = size_t{y} * settings.width + x;
    if (!pixel_sampling(film.stopped_at, p)) return; // adaptive sampling: this pixel has stopped
    uint32_t local_rays = 0;
    for (uint32_t s = first; s < end; ++s) {
        const PixelSample r = render_pixel_sample(scene, camera, settings, x, y, s);
        film_add(film, p, r, s);
        local_rays += r.ray_count;
    }
    atomicAdd(rays, static_cast<unsigned long long>(local_rays));
}

/// render_kernel with path regeneration (runtime/core/integrator.h): a lane whose path ended starts
/// its pixel's next sample at once instead of waiting for the warp's longest path. Same samples,
/// same order per pixel, so the same image.
__global__ void render_regenerated_kernel(SceneView scene, Camera camera, RenderSettings settings, FilmView film,
                                          uint32_t first, uint32_t end, unsigned long long* rays) {
    const uint32_t x = blockIdx.x * blockDim.x + threadIdx.x;
    const uint32_t y = blockIdx.y * blockDim.y + threadIdx.y;
    if (x >= settings.width || y >= settings.height) return;
    const size_t p = size_t{y} * settings.width + x;
    if (!pixel_sampling(film.stopped_at, p)) return; // adaptive sampling: this pixel has stopped
    uint32_t local_rays = 0;
    render_pixel_samples_regenerated(scene, camera, settings, x, y, first, end, film.bvh_heat != nullptr,
                                     [&](uint32_t s, const PixelSample& r) {
                                         film_add(film, p, r, s);
                                         local_rays += r.ray_count;
                                     });
    atomicAdd(rays, static_cast<unsigned long long>(local_rays));
}

/// SpreadSamples: one thread per (sampling pixel, sample) of samples [first, first + count), thread i
/// on pixel `active[i / count]` and sample first + i % count (a pixel's samples side by side, so a
/// warp shares its pixels' first bounces); the result goes to out[i] for add_spread_samples_kernel.
__global__ void render_spread_kernel(SceneView scene, Camera camera, RenderSettings settings, const uint32_t* active,
                                     uint32_t active_count, uint32_t first, uint32_t count, PixelSample* out,
                                     unsigned long long* rays) {
    const uint64_t i = uint64_t{blockIdx.x} * blockDim.x + threadIdx.x;
    if (i >= uint64_t{active_count} * count) return;
    const uint32_t p = active[i / count];
    const uint32_t s = first + static_cast<uint32_t>(i % count);
    const PixelSample r = render_pixel_sample(scene, camera, settings, p % settings.width, p / settings.width, s);
    out[i] = r;
    const unsigned lanes = __activemask();
    const unsigned warp_rays = __reduce_add_sync(lanes, r.ray_count);
    if ((threadIdx.x & 31u) == static_cast<unsigned>(__ffs(lanes) - 1)) atomicAdd(rays, static_cast<unsigned long long>(warp_rays));
}

/// One thread per sampling pixel: its `count` samples of render_spread_kernel added to the film in
/// index order, the adds render_kernel makes (so the same sums, bit for bit).
__global__ void add_spread_samples_kernel(FilmView film, const uint32_t* active, uint32_t active_count, uint32_t first,
                                          uint32_t count, const PixelSample* samples) {
    const uint32_t a = blockIdx.x * blockDim.x + threadIdx.x;
    if (a >= active_count) return;
    const PixelSample* mine = samples + uint64_t{a} * count;
    for (uint32_t k = 0; k < count; ++k) film_add(film, active[a], mine[k], first + k);
}

/// Copies host memory (possibly a file mapping) to the device through two pinned staging buffers, so
/// the host copy of one chunk overlaps the DMA of the previous one.
class Uploader {
  public:
    ~Uploader() {
        for (int i = 0; i < 2; ++i) {
            if (events_[i] != nullptr) cudaEventDestroy(events_[i]);
            if (staging_[i] != nullptr) cudaFreeHost(staging_[i]);
        }
        if (stream_ != nullptr) cudaStreamDestroy(stream_);
    }
    Status init() {
        KILN_CUDA_TRY(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
        for (int i = 0; i < 2; ++i) {
            KILN_CUDA_TRY(cudaMallocHost(&staging_[i], kChunk));
            KILN_CUDA_TRY(cudaEventCreateWithFlags(&events_[i], cudaEventDisableTiming));
        }
        return Status::success();
    }
    Status copy(void* device, const void* host, size_t bytes) {
        auto* dst = static_cast<uint8_t*>(device);
        const auto* src = static_cast<const uint8_t*>(host);
        for (size_t done = 0; done < bytes;) {
            const size_t n = bytes - done < kChunk ? bytes - done : kChunk;
            KILN_CUDA_TRY(cudaEventSynchronize(events_[next_])); // buffer free again
            std::memcpy(staging_[next_], src + done, n);
            KILN_CUDA_TRY(cudaMemcpyAsync(dst + done, staging_[next_], n, cudaMemcpyHostToDevice, stream_));
            KILN_CUDA_TRY(cudaEventRecord(events_[next_], stream_));
            next_ ^= 1;
            done += n;
        }
        return Status::success();
    }
    Status finish() {
        KILN_CUDA_TRY(cudaStreamSynchronize(stream_));
        return Status::success();
    }

  private:
    static constexpr size_t kChunk = size_t{32} << 20;
    cudaStream_t stream_ = nullptr;
    void* staging_[2] = {nullptr, nullptr};
    cudaEvent_t events_[2] = {nullptr, nullptr};
    int next_ = 0;
};

/// A begin and an end event for timing one stage, destroyed on every return path.
struct Events {
    cudaEvent_t begin = nullptr;
    cudaEvent_t end = nullptr;
    cudaError_t create() {
        const cudaError_t e = cudaEventCreate(&begin);
        return e != cudaSuccess ? e : cudaEventCreate(&end);
    }
    ~Events() {
        if (begin != nullptr) cudaEventDestroy(begin);
        if (end != nullptr) cudaEventDestroy(end);
    }
};

} // namespace

struct CudaRenderer::Impl {
    std::vector<void*> allocations;
    CudaRenderOptions options;
    std::unique_ptr<Wavefront> wavefront;
    DeviceTextures textures;
    StageTimes megakernel_times; ///< the megakernel has one stage: counted as "shade"
    SceneView device_scene;
    RenderSettings settings;
    Camera camera;
    FilmView film;
    uint32_t* stopped_device = nullptr;  ///< adaptive: the stop words the kernels read
    /// Adaptive: the same words on the host, for the means; stale after decisions on the device
    /// changed them (sync_stops reads them back).
    std::vector<uint32_t> stopped_host;
    bool stopped_host_stale = false;
    uint64_t stopped_pixels = 0;     ///< adaptive: pixels stopped
    uint64_t stopped_samples = 0;    ///< adaptive: the stopped pixels' samples (their stop words' sum)
    DeviceDecisions decisions;       ///< adaptive: the rule's kernels and buffers
    /// SpreadSamples: the pixels still sampling (rebuilt after the stop words change), the results
    /// of one launch (spread_capacity samples), and the device's resident threads (Automatic's bound).
    const uint32_t* active_device = nullptr;
    uint32_t active_count = 0;
    bool active_stale = true;
    bool active_uploaded = false;
    PixelSample* spread_buffer = nullptr;
    uint32_t spread_capacity = 0;
    uint32_t resident_threads = 0;
    size_t pixels = 0;
    unsigned long long* rays = nullptr;
    uint32_t samples_done = 0;
    uint64_t rays_total = 0;
    uint64_t rays_before = 0; ///< rays of the run a checkpoint continues (set_progress)
    CudaStartStats start;

    ~Impl() {
        for (void* p : allocations) cudaFree(p);
    }

    Status allocate(void** out, size_t bytes) {
        *out = nullptr;
        size_t free_bytes = 0, total = 0;
        const cudaError_t err = cudaMalloc(out, bytes == 0 ? 1 : bytes);
        if (err != cudaSuccess) {
            cudaGetLastError();
            cudaMemGetInfo(&free_bytes, &total);
            return Status::error("CUDA out of memory: needed " + std::to_string(bytes) + " bytes, " +
                                 std::to_string(free_bytes) + " free of " + std::to_string(total) +
                                 " (" + cudaGetErrorString(err) + ")");
        }
        allocations.push_back(*out);
        return Status::success();
    }

    template <class T>
    Status upload(Uploader& up, const T* host, uint32_t count, const T*& device) {
        device = nullptr;
        if (host == nullptr || count == 0) return Status::success();
        void* d = nullptr;
        const size_t bytes = sizeof(T) * count;
        KILN_TRY(allocate(&d, bytes));
        KILN_TRY(up.copy(d, host, bytes));
        start.upload_bytes += bytes;
        start.scene_bytes += bytes;
        device = static_cast<const T*>(d);
        return Status::success();
    }

    /// The pixels still sampling: their count after the stop words changed, and with `upload` their
    /// list on the device (for SpreadSamples: selected on the device in an adaptive render).
    Status update_active(bool upload) {
        if (active_stale) {
            active_count = static_cast<uint32_t>(pixels - stopped_pixels);
            active_stale = false;
            active_uploaded = false;
        }
        if (!upload || active_uploaded) return Status::success();
        if (stopped_device != nullptr) {
            KILN_TRY(decisions.list_sampling(stopped_device, active_count));
            active_device = decisions.active();
        } else if (active_device == nullptr) { // every pixel, once
            void* d = nullptr;
            KILN_TRY(allocate(&d, pixels * sizeof(uint32_t)));
            std::vector<uint32_t> list(pixels);
            for (size_t p = 0; p < pixels; ++p) list[p] = static_cast<uint32_t>(p);
            KILN_CUDA_TRY(cudaMemcpy(d, list.data(), list.size() * sizeof(uint32_t), cudaMemcpyHostToDevice));
            active_device = static_cast<const uint32_t*>(d);
        }
        active_uploaded = true;
        return Status::success();
    }

    /// The scene render_kernel (`--path-regen off`) traverses. On instanced scenes the trace
    /// layout faults there with an illegal address after some tens of millions of samples
    /// (spheres1m, dragons7m, dragons_box7m at 800x800 x 64 on an H200,
    /// bench/results/2026-12-21-h200-trace-only.md; not reproduced on the CPU under ASan or
    /// valgrind), while the regenerated kernel renders the same samples cleanly and the binary
    /// tree renders them cleanly in render_kernel: until the fault is found, render_kernel takes
    /// the binary tree there (the same hits but for ties).
    SceneView per_sample_scene() const {
        SceneView s = device_scene;
        if (s.instance_count != 0 && (s.flags & kSceneTraceBvh) != 0u && s.node_count != 0) s.flags &= ~kSceneTraceBvh;
        return s;
    }

    /// stopped_host as the device holds it.
    Status sync_stops() {
        if (!stopped_host_stale) return Status::success();
        KILN_CUDA_TRY(cudaSetDevice(options.device));
        KILN_CUDA_TRY(cudaMemcpy(stopped_host.data(), stopped_device, pixels * sizeof(uint32_t), cudaMemcpyDeviceToHost));
        stopped_host_stale = false;
        return Status::success();
    }

    /// The results buffer of SpreadSamples: a few times the device's resident threads (at least
    /// 2^16 samples), less where free memory says so.
    Status reserve_spread_buffer() {
        if (spread_buffer != nullptr) return Status::success();
        size_t free_bytes = 0, total = 0;
        KILN_CUDA_TRY(cudaMemGetInfo(&free_bytes, &total));
        uint64_t samples = options.spread_buffer_samples != 0
                               ? options.spread_buffer_samples
                               : std::max<uint64_t>(uint64_t{4} * resident_threads, uint64_t{1} << 16);
        samples = std::min<uint64_t>(samples, free_bytes / 4 / sizeof(PixelSample));
        if (samples == 0) return Status::error("CUDA renderer: no device memory for the spread samples' buffer");
        void* d = nullptr;
        KILN_TRY(allocate(&d, samples * sizeof(PixelSample)));
        spread_buffer = static_cast<PixelSample*>(d);
        spread_capacity = static_cast<uint32_t>(samples);
        return Status::success();
    }

    Status film_channel(bool enabled, size_t floats_per_pixel, float*& out, float init) {
        out = nullptr;
        if (!enabled) return Status::success();
        void* d = nullptr;
        KILN_TRY(allocate(&d, pixels * floats_per_pixel * sizeof(float)));
        start.film_bytes += pixels * floats_per_pixel * sizeof(float);
        if (init == 0.0f) {
            KILN_CUDA_TRY(cudaMemset(d, 0, pixels * floats_per_pixel * sizeof(float)));
        } else {
            std::vector<float> v(pixels * floats_per_pixel, init);
            KILN_CUDA_TRY(cudaMemcpy(d, v.data(), v.size() * sizeof(float), cudaMemcpyHostToDevice));
        }
        out = static_cast<float*>(d);
        return Status::success();
    }
};

namespace {

/// Device bytes the scene sections take once uploaded (what init uploads).
uint64_t device_scene_bytes(const SceneView& s) {
    return sizeof(format::SceneSettings) + uint64_t{sizeof(format::Material)} * s.material_count +
           uint64_t{sizeof(format::BvhNode)} * s.node_count +
           uint64_t{sizeof(format::WideBvhNode)} * s.wide_node_count +
           uint64_t{sizeof(format::TraceNode)} * s.trace_node_count +
           uint64_t{sizeof(*s.triangle_positions)} * s.triangle_count +
           uint64_t{sizeof(*s.triangle_attributes)} * s.triangle_count +
           uint64_t{sizeof(*s.analytics)} * s.analytic_count + uint64_t{sizeof(*s.lights)} * s.light_count +
           uint64_t{sizeof(format::TextureInfo)} * s.textures.count + s.textures.pixel_bytes +
           (s.triangle_tangents ? uint64_t{sizeof(format::TriangleTangents)} * s.triangle_count : 0) +
           (s.triangle_colors ? uint64_t{sizeof(format::TriangleColors)} * s.triangle_count : 0) +
           (s.triangle_uv1 ? uint64_t{sizeof(format::TriangleUvSet1)} * s.triangle_count : 0) +
           uint64_t{sizeof(format::Instance)} * s.instance_count + uint64_t{sizeof(format::Blas)} * s.blas_count;
}

/// Device bytes of the accumulation buffers init allocates.
uint64_t film_bytes(const RenderSettings& settings, const CudaRenderOptions& o) {
    // Adaptive: odd sums (3), stop word and cost sum (1 + 1, 4-byte words like the floats), and the
    // decisions' error and cost maps and list of pixels still sampling (3, DeviceDecisions).
    const uint64_t floats = 3 + (o.adaptive ? 8 : 0) + (o.albedo ? 3 : 0) + (o.normal ? 3 : 0) + (o.depth ? 1 : 0) +
                            (o.material_id ? 1 : 0) + (o.metal_rough ? 2 : 0) + (o.bvh_heat ? 1 : 0);
    return uint64_t{settings.width} * settings.height * floats * sizeof(float);
}

} // namespace

bool built() { return true; }

struct ContextPrewarm::Impl {
    std::thread thread;
    double seconds = 0.0;
};

ContextPrewarm::ContextPrewarm(int device) : impl_(std::make_unique<Impl>()) {
    Impl* m = impl_.get();
    try {
        m->thread = std::thread([m, device] {
            const Clock::time_point t = Clock::now();
            if (cudaSetDevice(device) == cudaSuccess && cudaFree(nullptr) == cudaSuccess) m->seconds = seconds_since(t);
            cudaGetLastError(); // no device: the renderer reports it when it is asked for
        });
    } catch (const std::system_error&) { // no thread: init creates the context as before
    }
}

ContextPrewarm::~ContextPrewarm() { join(); }

double ContextPrewarm::join() {
    if (impl_->thread.joinable()) impl_->thread.join();
    return impl_->seconds;
}

namespace {

/// Why cudaGetDeviceCount failed, in the user's terms: the runtime's own text for a missing driver
/// is "CUDA driver version is insufficient for CUDA runtime version", which reads as "update the
/// driver" on a machine that has none.
std::string device_count_failure(cudaError_t err) {
    int driver = 0, runtime = 0;
    cudaDriverGetVersion(&driver); // 0 when no driver is installed
    cudaRuntimeGetVersion(&runtime);
    if (err == cudaErrorInsufficientDriver && driver == 0) return "no NVIDIA driver was found";
    if (err == cudaErrorInsufficientDriver) {
        return "the NVIDIA driver supports CUDA " + std::to_string(driver / 1000) + "." +
               std::to_string(driver % 1000 / 10) + ", this kiln-render needs CUDA " +
               std::to_string(runtime / 1000) + "." + std::to_string(runtime % 1000 / 10) + "; update the driver";
    }
    if (err == cudaErrorNoDevice) return "no NVIDIA GPU was found";
    return cudaGetErrorString(err);
}

} // namespace

int device_count(std::string* why) {
    int n = 0;
    const cudaError_t err = cudaGetDeviceCount(&n);
    if (err != cudaSuccess) {
        cudaGetLastError();
        if (why != nullptr) *why = device_count_failure(err);
        return 0;
    }
    if (n == 0 && why != nullptr) *why = "no NVIDIA GPU was found";
    return n;
}

CudaRenderer::CudaRenderer() : impl_(std::make_unique<Impl>()) {}
CudaRenderer::~CudaRenderer() = default;

Status CudaRenderer::init(const SceneView& host, const RenderSettings& settings,
                          const CudaRenderOptions& options) {
    Impl& m = *impl_;
    if (host.settings == nullptr) return Status::error("CUDA renderer: the scene has no settings");
    if (settings.width == 0 || settings.height == 0) return Status::error("CUDA renderer: empty image");

    Clock::time_point t = Clock::now();
    KILN_CUDA_TRY(cudaSetDevice(options.device));
    KILN_CUDA_TRY(cudaFree(nullptr)); // creates the context
    m.start.context_seconds = seconds_since(t);
    cudaDeviceProp prop{};
    KILN_CUDA_TRY(cudaGetDeviceProperties(&prop, options.device));
    m.start.device_name = prop.name;
    m.resident_threads = static_cast<uint32_t>(prop.multiProcessorCount) * static_cast<uint32_t>(prop.maxThreadsPerMultiProcessor);
    size_t free_bytes = 0, total = 0;
    KILN_CUDA_TRY(cudaMemGetInfo(&free_bytes, &total));
    m.start.device_free_before = free_bytes;
    m.start.device_total = total;

    // Fail before uploading anything when the scene and the film cannot fit.
    const uint64_t scene_needed = device_scene_bytes(host);
    const uint64_t film_needed = film_bytes(settings, options);
    if (scene_needed + film_needed > free_bytes) {
        return Status::error("the scene does not fit in device memory: it needs " + std::to_string(scene_needed) +
                             " bytes of scene data + " + std::to_string(film_needed) + " bytes of film, " +
                             std::to_string(free_bytes) + " bytes are free of " + std::to_string(total) + " on " +
                             prop.name + " (render it with --backend cpu, or at a lower --res / fewer --aov)");
    }

    t = Clock::now();
    Uploader up;
    KILN_TRY(up.init());
    SceneView& d = m.device_scene;
    d = host;
    KILN_TRY(m.upload(up, host.settings, 1u, d.settings));
    KILN_TRY(m.upload(up, host.materials, host.material_count, d.materials));
    KILN_TRY(m.upload(up, host.nodes, host.node_count, d.nodes));
    KILN_TRY(m.upload(up, host.wide_nodes, options.wide_bvh ? host.wide_node_count : 0u, d.wide_nodes));
    if (!options.wide_bvh) d.wide_node_count = 0;
    const bool trace = options.trace_bvh && !options.wide_bvh;
    KILN_TRY(m.upload(up, host.trace_nodes, trace ? host.trace_node_count : 0u, d.trace_nodes));
    if (!trace) d.trace_node_count = 0;
    d.flags &= ~(kSceneWideBvh | kSceneWideUnordered | kSceneTraceBvh);
    if (options.wide_bvh && d.wide_node_count != 0) d.flags |= kSceneWideBvh | (options.wide_ordered ? 0u : kSceneWideUnordered);
    if (d.trace_node_count != 0) d.flags |= kSceneTraceBvh;
    KILN_TRY(m.upload(up, host.triangle_positions, host.triangle_count, d.triangle_positions));
    KILN_TRY(m.upload(up, host.triangle_attributes, host.triangle_count, d.triangle_attributes));
    KILN_TRY(m.upload(up, host.analytics, host.analytic_count, d.analytics));
    KILN_TRY(m.upload(up, host.lights, host.light_count, d.lights));
    KILN_TRY(m.upload(up, host.light_alias, host.light_alias ? host.light_count : 0u, d.light_alias));
    KILN_TRY(m.upload(up, host.environments, host.environment_count, d.environments));
    if (host.environment_data_size > 0xffffffffull) return Status::error("CUDA: EnvironmentData over 4 GiB");
    KILN_TRY(m.upload(up, host.environment_data, static_cast<uint32_t>(host.environment_data_size), d.environment_data));
    KILN_TRY(m.upload(up, host.triangle_tangents, host.triangle_tangents ? host.triangle_count : 0u,
                      d.triangle_tangents));
    KILN_TRY(m.upload(up, host.triangle_colors, host.triangle_colors ? host.triangle_count : 0u, d.triangle_colors));
    KILN_TRY(m.upload(up, host.triangle_uv1, host.triangle_uv1 ? host.triangle_count : 0u, d.triangle_uv1));
    KILN_TRY(m.upload(up, host.instances, host.instance_count, d.instances));
    KILN_TRY(m.upload(up, host.blases, host.blas_count, d.blases));
    KILN_TRY(up.finish());
    if (options.inject_fault) { // the allocations stay in m.allocations and are freed as usual
        const auto unmapped = uintptr_t{256};
        d.nodes = reinterpret_cast<const format::BvhNode*>(unmapped);
        if (d.wide_nodes != nullptr) d.wide_nodes = reinterpret_cast<const format::WideBvhNode*>(unmapped);
        if (d.trace_nodes != nullptr) d.trace_nodes = reinterpret_cast<const format::TraceNode*>(unmapped);
    }
    uint64_t texture_bytes = 0;
    KILN_TRY(m.textures.create(host.textures, options.hardware_textures, d.textures, texture_bytes));
    m.start.upload_bytes += texture_bytes;
    m.start.scene_bytes += texture_bytes;
    m.start.upload_seconds = seconds_since(t);

    m.settings = settings;
    m.camera = make_camera(*host.settings, settings.width, settings.height);
    m.pixels = size_t{settings.width} * settings.height;
    KILN_TRY(m.film_channel(true, 3, m.film.radiance, 0.0f));
    KILN_TRY(m.film_channel(options.albedo, 3, m.film.albedo, 0.0f));
    KILN_TRY(m.film_channel(options.normal, 3, m.film.normal, 0.0f));
    KILN_TRY(m.film_channel(options.depth, 1, m.film.depth, 0.0f));
    KILN_TRY(m.film_channel(options.material_id, 1, m.film.material_id, -1.0f));
    KILN_TRY(m.film_channel(options.metal_rough, 2, m.film.metal_rough, 0.0f));
    KILN_TRY(m.film_channel(options.bvh_heat, 1, m.film.bvh_heat, 0.0f));
    void* rays = nullptr;
    KILN_TRY(m.allocate(&rays, sizeof(unsigned long long)));
    KILN_CUDA_TRY(cudaMemset(rays, 0, sizeof(unsigned long long)));
    KILN_TRY(m.film_channel(options.adaptive, 3, m.film.radiance_odd, 0.0f));
    if (options.adaptive) {
        void* stops = nullptr;
        KILN_TRY(m.allocate(&stops, m.pixels * sizeof(uint32_t)));
        KILN_CUDA_TRY(cudaMemset(stops, 0, m.pixels * sizeof(uint32_t)));
        m.start.film_bytes += m.pixels * sizeof(uint32_t);
        m.stopped_device = static_cast<uint32_t*>(stops);
        m.stopped_host.assign(m.pixels, 0u);
        m.film.stopped_at = m.stopped_device;
        void* cost_sums = nullptr;
        KILN_TRY(m.allocate(&cost_sums, m.pixels * sizeof(uint32_t)));
        KILN_CUDA_TRY(cudaMemset(cost_sums, 0, m.pixels * sizeof(uint32_t)));
        m.start.film_bytes += m.pixels * sizeof(uint32_t);
        m.film.cost_sum = static_cast<uint32_t*>(cost_sums);
        KILN_TRY(m.decisions.init(settings.width, settings.height));
        m.start.film_bytes += m.decisions.allocated_bytes();
    }
    m.rays = static_cast<unsigned long long*>(rays);
    m.options = options;
    if (options.pipeline == Pipeline::Wavefront) {
        KILN_CUDA_TRY(cudaMemGetInfo(&free_bytes, &total));
        const bool firsts = options.albedo || options.normal || options.depth || options.material_id ||
                            options.metal_rough || options.bvh_heat;
        m.wavefront = std::make_unique<Wavefront>();
        KILN_TRY(m.wavefront->init(d, settings, m.camera, m.film, firsts, options.sort,
                                   options.per_class_kernels, options.compact,
                                   free_bytes / 2, options.max_samples_per_wave));
        m.start.queue_bytes = m.wavefront->queue_bytes();
        m.start.path_capacity = m.wavefront->path_capacity();
    }
    KILN_CUDA_TRY(cudaMemGetInfo(&free_bytes, &total));
    m.start.device_free_after = free_bytes;
    return Status::success();
}

Status CudaRenderer::render_samples(uint32_t end) {
    Impl& m = *impl_;
    if (end < m.samples_done) return Status::error("CUDA renderer: samples already rendered");
    if (end == m.samples_done) return Status::success();
    KILN_TRY(render_range(m.samples_done, end));
    m.samples_done = end;
    return Status::success();
}

Status CudaRenderer::render_range(uint32_t first, uint32_t end) {
    Impl& m = *impl_;
    if (end < first) return Status::error("CUDA renderer: reversed sample range");
    if (end == first) return Status::success();
    KILN_CUDA_TRY(cudaSetDevice(m.options.device)); // callers may be on another thread
    if (m.wavefront) {
        KILN_TRY(m.wavefront->render(first, end));
        m.rays_total = m.rays_before + m.wavefront->rays();
        return Status::success();
    }
    KILN_TRY(m.update_active(false));
    // The spread kernels index pixels with 32 bits. Automatic leaves instanced scenes to the
    // per-pixel kernels: render_spread_kernel faults on them with an illegal address after some
    // millions of samples, with either tree (spheres1m, dragons7m on an H200,
    // bench/results/2026-12-21-h200-trace-only.md), where the regenerated kernel renders the same
    // samples cleanly; `--spread-samples on` still spreads them.
    const bool automatic = m.active_count < m.resident_threads && m.device_scene.instance_count == 0;
    const bool spread = m.pixels <= 0xffffffffu &&
                        (m.options.spread_samples == SpreadSamples::On ||
                         (m.options.spread_samples == SpreadSamples::Automatic && automatic));
    if (spread) {
        KILN_TRY(m.update_active(true));
        KILN_TRY(m.reserve_spread_buffer());
    }
    Events events;
    KILN_CUDA_TRY(events.create());
    KILN_CUDA_TRY(cudaEventRecord(events.begin));
    if (spread) {
        if (m.active_count > 0) { // none left sampling: nothing to launch
            // As many samples per launch as the buffer holds for the pixels still sampling; with more
            // pixels than the buffer holds, one sample of a slice of them per launch.
            const uint32_t count = std::max<uint32_t>(1u, std::min<uint32_t>(end - first, m.spread_capacity / m.active_count));
            const uint32_t slice = std::min<uint32_t>(m.active_count, m.spread_capacity / count);
            for (uint32_t s = first; s < end; s += std::min(count, end - s)) {
                const uint32_t n = std::min(count, end - s);
                for (uint32_t a = 0; a < m.active_count; a += slice) {
                    const uint32_t pixels = std::min(slice, m.active_count - a);
                    const uint64_t threads = uint64_t{pixels} * n;
                    render_spread_kernel<<<static_cast<unsigned>((threads + 127) / 128), 128>>>(
                        m.device_scene, m.camera, m.settings, m.active_device + a, pixels, s, n, m.spread_buffer, m.rays);
                    KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "render_spread_kernel");
                    add_spread_samples_kernel<<<(pixels + 127) / 128, 128>>>(m.film, m.active_device + a, pixels, s, n,
                                                                            m.spread_buffer);
                    KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "add_spread_samples_kernel");
                }
            }
        }
    } else {
        const dim3 block(16, 8);
        const dim3 grid((m.settings.width + block.x - 1) / block.x, (m.settings.height + block.y - 1) / block.y);
        if (m.options.regenerate) {
            render_regenerated_kernel<<<grid, block>>>(m.device_scene, m.camera, m.settings, m.film, first, end, m.rays);
        } else {
            render_kernel<<<grid, block>>>(m.per_sample_scene(), m.camera, m.settings, m.film, first, end, m.rays);
        }
        KILN_CUDA_KERNEL_TRY(cudaGetLastError(), "render_kernel");
    }
    KILN_CUDA_TRY(cudaEventRecord(events.end));
    KILN_CUDA_KERNEL_TRY(cudaDeviceSynchronize(), spread ? "render_spread_kernel" : "render_kernel");
    float ms = 0.0f;
    KILN_CUDA_TRY(cudaEventElapsedTime(&ms, events.begin, events.end));
    m.megakernel_times.shade_ms += static_cast<double>(ms);
    unsigned long long rays = 0;
    KILN_CUDA_TRY(cudaMemcpy(&rays, m.rays, sizeof(rays), cudaMemcpyDeviceToHost));
    m.rays_total = m.rays_before + rays;
    return Status::success();
}

uint32_t CudaRenderer::samples_done() const { return impl_->samples_done; }
uint64_t CudaRenderer::rays_traced() const { return impl_->rays_total; }
const CudaStartStats& CudaRenderer::start_stats() const { return impl_->start; }
StageTimes CudaRenderer::stage_times() const {
    return impl_->wavefront ? impl_->wavefront->times() : impl_->megakernel_times;
}

namespace {

/// Downloads `pixels` x `per_pixel` floats; with `divide`, each pixel's sums over its own sample
/// count (the float reciprocal, as the CPU backend does; 0 without samples).
Status download_mean(const float* device, size_t pixels, size_t per_pixel, const std::vector<uint32_t>& stopped,
                     uint32_t samples, bool divide, std::vector<float>& out) {
    out.assign(pixels * per_pixel, 0.0f);
    if (device == nullptr) return Status::error("CUDA renderer: channel not enabled");
    KILN_CUDA_TRY(cudaMemcpy(out.data(), device, out.size() * sizeof(float), cudaMemcpyDeviceToHost));
    if (!divide) return Status::success();
    const uint32_t* stop = stopped.empty() ? nullptr : stopped.data();
    for (size_t p = 0; p < pixels; ++p) {
        const uint32_t count = pixel_sample_count(stop, p, samples);
        // A pixel without samples is 0, as the CPU's per_pixel_mean writes it (not sum * 0).
        const float inv = count > 0 ? 1.0f / static_cast<float>(count) : 0.0f;
        for (size_t c = 0; c < per_pixel; ++c) out[p * per_pixel + c] = count > 0 ? out[p * per_pixel + c] * inv : 0.0f;
    }
    return Status::success();
}

} // namespace

namespace {

/// The device sums of channel `name` ("radiance" or a first-hit channel) and floats per pixel.
float* channel_pointer(const FilmView& f, const std::string& name, size_t& per_pixel) {
    struct Entry {
        const char* name;
        float* p;
        size_t n;
    };
    const Entry entries[] = {{"radiance", f.radiance, 3}, {"albedo", f.albedo, 3},       {"normal", f.normal, 3},
                             {"depth", f.depth, 1},       {"material_id", f.material_id, 1},
                             {"metal_rough", f.metal_rough, 2}, {"bvh_heat", f.bvh_heat, 1},
                             {"radiance_odd", f.radiance_odd, 3}};
    for (const Entry& e : entries) {
        if (name == e.name) {
            per_pixel = e.n;
            return e.p;
        }
    }
    per_pixel = 0;
    return nullptr;
}

} // namespace

Status CudaRenderer::channel_sums(const std::string& name, std::vector<float>& out) const {
    KILN_CUDA_TRY(cudaSetDevice(impl_->options.device));
    size_t per_pixel = 0;
    const float* p = channel_pointer(impl_->film, name, per_pixel);
    if (p == nullptr) return Status::error("CUDA renderer: channel " + name + " not enabled");
    KILN_TRY(impl_->sync_stops());
    return download_mean(p, impl_->pixels, per_pixel, impl_->stopped_host, impl_->samples_done, false, out);
}

Status CudaRenderer::set_channel_sums(const std::string& name, const std::vector<float>& in) {
    KILN_CUDA_TRY(cudaSetDevice(impl_->options.device));
    size_t per_pixel = 0;
    float* p = channel_pointer(impl_->film, name, per_pixel);
    if (p == nullptr) return Status::error("CUDA renderer: channel " + name + " not enabled");
    if (in.size() != impl_->pixels * per_pixel) {
        return Status::error("CUDA renderer: saved channel " + name + " has " + std::to_string(in.size()) +
                             " floats, this image needs " + std::to_string(impl_->pixels * per_pixel));
    }
    KILN_CUDA_TRY(cudaMemcpy(p, in.data(), in.size() * sizeof(float), cudaMemcpyHostToDevice));
    return Status::success();
}

Status CudaRenderer::set_progress(uint32_t samples_done, uint64_t rays) {
    Impl& m = *impl_;
    if (m.samples_done != 0) return Status::error("CUDA renderer: set_progress after rendering started");
    m.samples_done = samples_done;
    m.rays_before = rays;
    m.rays_total = rays;
    return Status::success();
}

Status CudaRenderer::set_stopped(const std::vector<uint32_t>& stopped_at) {
    Impl& m = *impl_;
    if (m.stopped_device == nullptr || stopped_at.size() != m.pixels) {
        return Status::error("CUDA renderer: " + std::to_string(stopped_at.size()) + " stop words for " +
                             (m.stopped_device ? std::to_string(m.pixels) + " pixels" : "a render without adaptive sampling"));
    }
    KILN_CUDA_TRY(cudaSetDevice(m.options.device));
    KILN_CUDA_TRY(cudaMemcpy(m.stopped_device, stopped_at.data(), m.pixels * sizeof(uint32_t), cudaMemcpyHostToDevice));
    m.stopped_host = stopped_at;
    m.stopped_host_stale = false;
    m.stopped_pixels = 0;
    m.stopped_samples = 0;
    for (uint32_t s : stopped_at) {
        m.stopped_pixels += s != 0 ? 1u : 0u;
        m.stopped_samples += s;
    }
    m.active_stale = true;
    return Status::success();
}

Status CudaRenderer::decide_stops(const StopRule& rule, uint32_t samples_done, uint64_t& stopped_now) {
    Impl& m = *impl_;
    stopped_now = 0;
    if (m.stopped_device == nullptr) return Status::error("CUDA renderer: no adaptive sampling in this render");
    KILN_CUDA_TRY(cudaSetDevice(m.options.device));
    KILN_TRY(m.decisions.decide(m.film, m.stopped_device, rule, samples_done, stopped_now));
    if (stopped_now == 0) return Status::success();
    m.stopped_pixels += stopped_now;
    m.stopped_samples += stopped_now * samples_done;
    m.stopped_host_stale = true;
    m.active_stale = true;
    return Status::success();
}

Status CudaRenderer::stop_words(std::vector<uint32_t>& out) const {
    KILN_TRY(impl_->sync_stops());
    out = impl_->stopped_host;
    return Status::success();
}

Status CudaRenderer::cost_sums(std::vector<uint32_t>& out) const {
    const Impl& m = *impl_;
    if (m.film.cost_sum == nullptr) return Status::error("CUDA renderer: no cost sums without adaptive sampling");
    KILN_CUDA_TRY(cudaSetDevice(m.options.device));
    out.resize(m.pixels);
    KILN_CUDA_TRY(cudaMemcpy(out.data(), m.film.cost_sum, m.pixels * sizeof(uint32_t), cudaMemcpyDeviceToHost));
    return Status::success();
}

Status CudaRenderer::set_cost_sums(const std::vector<uint32_t>& in) {
    Impl& m = *impl_;
    if (m.film.cost_sum == nullptr || in.size() != m.pixels) {
        return Status::error("CUDA renderer: saved cost sums cover " + std::to_string(in.size()) + " pixels, " +
                             (m.film.cost_sum ? "this image has " + std::to_string(m.pixels)
                                             : std::string("this render has no adaptive sampling")));
    }
    KILN_CUDA_TRY(cudaSetDevice(m.options.device));
    KILN_CUDA_TRY(cudaMemcpy(m.film.cost_sum, in.data(), m.pixels * sizeof(uint32_t), cudaMemcpyHostToDevice));
    return Status::success();
}

uint64_t CudaRenderer::pixel_samples() const {
    const Impl& m = *impl_;
    return (uint64_t{m.pixels} - m.stopped_pixels) * m.samples_done + m.stopped_samples;
}

Status CudaRenderer::mean_radiance(std::vector<float>& out) const {
    KILN_CUDA_TRY(cudaSetDevice(impl_->options.device));
    KILN_TRY(impl_->sync_stops());
    return download_mean(impl_->film.radiance, impl_->pixels, 3, impl_->stopped_host, impl_->samples_done, true, out);
}

Status CudaRenderer::mean_channel(const std::string& name, std::vector<float>& out) const {
    Impl& m = *impl_;
    KILN_TRY(m.sync_stops());
    if (name == "spp") { // counts, not sums (host::Aov::Spp)
        out.resize(m.pixels);
        const uint32_t* stop = m.stopped_host.empty() ? nullptr : m.stopped_host.data();
        for (size_t p = 0; p < m.pixels; ++p) out[p] = static_cast<float>(pixel_sample_count(stop, p, m.samples_done));
        return Status::success();
    }
    size_t per_pixel = 0;
    const float* p = channel_pointer(m.film, name, per_pixel);
    if (per_pixel == 0 || name == "radiance_odd") return Status::error("CUDA renderer: unknown channel " + name);
    if (p == nullptr) { // a channel this render does not record, as the CPU renderer gives it
        out.clear();
        return Status::success();
    }
    KILN_CUDA_TRY(cudaSetDevice(m.options.device));
    return download_mean(p, m.pixels, per_pixel, m.stopped_host, m.samples_done, name != "material_id", out);
}

} // namespace kiln::cuda
