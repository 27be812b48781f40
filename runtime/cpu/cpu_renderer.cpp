#include "runtime/cpu/cpu_renderer.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <thread>

namespace kiln::cpu {
Status CpuRenderer::init(const SceneView& scene, const RenderSettings& settings,
                         const CpuRenderOptions& options) {
    if (scene.settings == nullptr) return Status::error("CPU renderer: the scene has no settings");
    if (settings.width == 0 || settings.height == 0) {
        return Status::error("CPU renderer: empty image (" + std::to_string(settings.width) + "x" +
                             std::to_string(settings.height) + ")");
    }
    if (options.tile_size == 0) return Status::error("CPU renderer: tile size must be positive");
    if ((options.aov_mask & ~host::kAllAovs) != 0) {
        return Status::error("CPU renderer: unknown AOV bits in the mask");
    }
    scene_ = &scene;
    bvh_build_seconds_ = 0.0;
    // A one-leaf tree keeps the reference traversal: the wide one cannot pay there (cpu_bvh.h).
    if (options.bvh == CpuBvh::Wide && wide_bvh_pays(scene)) {
        const auto start = std::chrono::steady_clock::now();
        wide_view_ = scene;
        KILN_TRY(wide_.build(wide_view_));
        KILN_TRY(wide_.attach(wide_view_, options.isa));
        bvh_build_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        scene_ = &wide_view_;
    }
    settings_ = settings;
    camera_ = make_camera(*scene.settings, settings.width, settings.height);
    threads_ = options.threads != 0 ? options.threads
                                    : std::max(1u, std::thread::hardware_concurrency());
    // A tile larger than the image is the image: clamping keeps (edge + tile - 1) from wrapping
    // around in 32 bits (a tile of 2^32 - 1 made zero tiles and zero threads).
    tile_size_ = std::min(options.tile_size, std::max(settings.width, settings.height));
    auto tiles = [&](uint32_t edge) { return (uint64_t{edge} + tile_size_ - 1) / tile_size_; };
    // Tile indices are 32-bit (1-pixel tiles of a 65536x65536 image are 2^32); the image does not
    // depend on the tile size, so a larger tile changes nothing but the count.
    while (tiles(settings.width) * tiles(settings.height) > UINT32_MAX) tile_size_ *= 2;
    tiles_x_ = static_cast<uint32_t>(tiles(settings.width));
    tiles_y_ = static_cast<uint32_t>(tiles(settings.height));
    threads_ = std::min(threads_, tiles_x_ * tiles_y_);
    aov_mask_ = options.aov_mask & ~host::aov_bit(host::Aov::Spp); // counts, not film sums
    samples_done_ = 0;
    totals_ = {};
    const size_t pixels = size_t{settings.width} * settings.height;
    radiance_.assign(pixels * 3, 0.0f);
    radiance_odd_.assign(options.adaptive ? pixels * 3 : 0, 0.0f);
    stopped_at_.assign(options.adaptive ? pixels : 0, 0u);
    cost_sum_.assign(options.adaptive ? pixels : 0, 0u);
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        if (aov_mask_ & (1u << i)) {
            // Material ids start at "miss" so a pixel never rendered reads as background.
            const float init = static_cast<host::Aov>(i) == host::Aov::MaterialId ? -1.0f : 0.0f;
            aovs_[i].assign(pixels * host::kAovDescs[i].channels, init);
        } else {
            aovs_[i].clear();
        }
    }
    return Status::success();
}

void CpuRenderer::render_tile(uint32_t tile, uint32_t first, uint32_t end, PassStats& stats) {
    const uint32_t x0 = (tile % tiles_x_) * tile_size_;
    const uint32_t y0 = (tile / tiles_x_) * tile_size_;
    const uint32_t x1 = std::min(x0 + tile_size_, settings_.width);
    const uint32_t y1 = std::min(y0 + tile_size_, settings_.height);
    const SceneView& scene = *scene_;
    auto aov = [this](host::Aov a) {
        std::vector<float>& v = aovs_[static_cast<uint32_t>(a)];
        return v.empty() ? nullptr : v.data();
    };
    FilmView film;
    film.radiance = radiance_.data();
    film.albedo = aov(host::Aov::Albedo);
    film.normal = aov(host::Aov::Normal);
    film.depth = aov(host::Aov::Depth);
    film.material_id = aov(host::Aov::MaterialId);
    film.metal_rough = aov(host::Aov::MetalRough);
    film.bvh_heat = aov(host::Aov::BvhHeat);
    film.radiance_odd = radiance_odd_.empty() ? nullptr : radiance_odd_.data();
    film.stopped_at = stopped_at_.empty() ? nullptr : stopped_at_.data();
    film.cost_sum = cost_sum_.empty() ? nullptr : cost_sum_.data();
    uint64_t rays = 0;
    uint64_t samples = 0;
    uint64_t nonfinite = 0;
    // The first-hit channels only where an AOV records one (film_add reads no other).
    const bool first_hit_channels = aov_mask_ != 0;

    for (uint32_t y = y0; y < y1; ++y) {
        for (uint32_t x = x0; x < x1; ++x) {
            const size_t p = size_t{y} * settings_.width + x;
            if (!pixel_sampling(film.stopped_at, p)) continue;
            samples += end - first;
            // film_add (runtime/core/film.h, shared with the GPU) adds one sample at a time; we
            // add them in index order, so the sums do not depend on how samples are split into
            // passes, on the tile size or on the thread count.
            for (uint32_t s = first; s < end; ++s) {
                const PixelSample r =
                    render_pixel_sample(scene, camera_, settings_, x, y, s, first_hit_channels);
                film_add(film, p, r, s);
                rays += r.ray_count;
                nonfinite += is_finite(r.radiance) ? 0u : 1u;
            }
        }
    }
    stats.samples += samples;
    stats.rays += rays;
    stats.nonfinite_samples += nonfinite;
}

void CpuRenderer::worker(uint32_t first, uint32_t end, PassStats& stats) {
    const uint32_t tile_count = tiles_x_ * tiles_y_;
    for (;;) {
        const uint32_t tile = next_tile_.fetch_add(1, std::memory_order_relaxed);
        if (tile >= tile_count) return;
        render_tile(tile, first, end, stats);
    }
}

Status CpuRenderer::render_samples(uint32_t end, PassStats* stats) {
    if (scene_ == nullptr) return Status::error("CPU renderer: render_samples before init");
    const uint32_t first = samples_done_;
    if (end < first) {
        return Status::error("CPU renderer: samples [0, " + std::to_string(first) +
                             ") are already rendered, cannot render up to " + std::to_string(end));
    }
    KILN_TRY(render_range(first, end, stats));
    samples_done_ = end;
    return Status::success();
}

Status CpuRenderer::render_range(uint32_t first, uint32_t end, PassStats* stats) {
    if (scene_ == nullptr) return Status::error("CPU renderer: render_range before init");
    if (end < first) return Status::error("CPU renderer: reversed sample range");
    PassStats pass;
    if (end > first) {
        next_tile_.store(0, std::memory_order_relaxed);
        std::vector<PassStats> per_thread(threads_);
        std::vector<std::thread> pool;
        pool.reserve(threads_ - 1);
        for (uint32_t t = 1; t < threads_; ++t) {
            pool.emplace_back([this, first, end, &per_thread, t] {
                worker(first, end, per_thread[t]);
            });
        }
        worker(first, end, per_thread[0]);
        for (std::thread& th : pool) th.join();
        for (const PassStats& s : per_thread) {
            pass.samples += s.samples;
            pass.rays += s.rays;
            pass.nonfinite_samples += s.nonfinite_samples;
        }
    }
    totals_.samples += pass.samples;
    totals_.rays += pass.rays;
    totals_.nonfinite_samples += pass.nonfinite_samples;
    if (stats != nullptr) *stats = pass;
    return Status::success();
}

Status CpuRenderer::restore(uint32_t samples_done, const PassStats& totals, const std::vector<float>& radiance,
                            const std::vector<float> (&aovs)[host::kAovCount]) {
    if (scene_ == nullptr) return Status::error("CPU renderer: restore before init");
    if (samples_done_ != 0) return Status::error("CPU renderer: restore after rendering started");
    if (radiance.size() != radiance_.size()) {
        return Status::error("CPU renderer: saved radiance has " + std::to_string(radiance.size()) +
                             " floats, this image needs " + std::to_string(radiance_.size()));
    }
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        if (aovs[i].size() != aovs_[i].size()) {
            return Status::error(std::string("CPU renderer: saved AOV ") + host::kAovDescs[i].name + " has " +
                                 std::to_string(aovs[i].size()) + " floats, this render needs " +
                                 std::to_string(aovs_[i].size()));
        }
    }
    radiance_ = radiance;
    for (uint32_t i = 0; i < host::kAovCount; ++i) aovs_[i] = aovs[i];
    samples_done_ = samples_done;
    totals_ = totals;
    return Status::success();
}

Status CpuRenderer::set_stopped(const std::vector<uint32_t>& stopped_at) {
    if (stopped_at.size() != stopped_at_.size()) {
        return Status::error("CPU renderer: " + std::to_string(stopped_at.size()) +
                             " stop words for an adaptive state of " + std::to_string(stopped_at_.size()) +
                             " pixels (adaptive sampling not enabled?)");
    }
    stopped_at_ = stopped_at;
    return Status::success();
}

Status CpuRenderer::restore_adaptive(const std::vector<float>& radiance_odd,
                                     const std::vector<uint32_t>& stopped_at, const std::vector<uint32_t>& cost_sum) {
    if (radiance_odd.size() != radiance_odd_.size()) {
        return Status::error("CPU renderer: saved odd-sample radiance has " + std::to_string(radiance_odd.size()) +
                             " floats, this render needs " + std::to_string(radiance_odd_.size()));
    }
    if (cost_sum.size() != cost_sum_.size()) {
        return Status::error("CPU renderer: saved cost sums cover " + std::to_string(cost_sum.size()) +
                             " pixels, this render needs " + std::to_string(cost_sum_.size()));
    }
    KILN_TRY(set_stopped(stopped_at));
    radiance_odd_ = radiance_odd;
    cost_sum_ = cost_sum;
    return Status::success();
}

namespace {

/// Sums divided by each pixel's own sample count (the float reciprocal, as the GPU does), `n`
/// floats per pixel; pixels without samples read 0.
std::vector<float> per_pixel_mean(const std::vector<float>& sum, size_t n, const std::vector<uint32_t>& stopped_at,
                                  uint32_t samples_done) {
    std::vector<float> out(sum.size(), 0.0f);
    const uint32_t* stop = stopped_at.empty() ? nullptr : stopped_at.data();
    for (size_t p = 0; p * n < sum.size(); ++p) {
        const uint32_t count = pixel_sample_count(stop, p, samples_done);
        if (count == 0) continue;
        const float inv = 1.0f / static_cast<float>(count);
        for (size_t c = 0; c < n; ++c) out[p * n + c] = sum[p * n + c] * inv;
    }
    return out;
}

} // namespace

std::vector<float> CpuRenderer::mean_radiance() const {
    return per_pixel_mean(radiance_, 3, stopped_at_, samples_done_);
}

std::vector<float> CpuRenderer::mean_aov(host::Aov aov) const {
    if (aov == host::Aov::Spp) {
        const size_t pixels = radiance_.size() / 3;
        std::vector<float> out(pixels);
        const uint32_t* stop = stopped_at_.empty() ? nullptr : stopped_at_.data();
        for (size_t p = 0; p < pixels; ++p) out[p] = static_cast<float>(pixel_sample_count(stop, p, samples_done_));
        return out;
    }
    const std::vector<float>& sum = aovs_[static_cast<uint32_t>(aov)];
    if (aov == host::Aov::MaterialId) return sum;
    return per_pixel_mean(sum, host::aov_desc(aov).channels, stopped_at_, samples_done_);
}

} // namespace kiln::cpu
