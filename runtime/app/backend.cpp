#include "runtime/app/backend.h"

#include "runtime/cpu/cpu_renderer.h"
#include "runtime/cuda/cuda_renderer.h"

#include <cstdio>
#include <cstdlib>

namespace kiln::app {

namespace {

class CpuBackend final : public RenderBackend {
  public:
    Status init(const SceneView& scene, const RenderSettings& settings, const BackendOptions& o) {
        cpu::CpuRenderOptions ro;
        ro.threads = o.threads;
        ro.tile_size = o.tile_size;
        ro.aov_mask = o.aov_mask;
        ro.adaptive = o.adaptive;
        ro.bvh = o.cpu_wide_bvh ? cpu::CpuBvh::Wide : cpu::CpuBvh::Reference;
        return renderer_.init(scene, settings, ro);
    }
    const char* name() const override { return "cpu"; }
    Status render_samples(uint32_t end) override { return renderer_.render_samples(end); }
    Status render_range(uint32_t first, uint32_t end) override { return renderer_.render_range(first, end); }
    uint32_t samples_done() const override { return renderer_.samples_done(); }
    uint64_t samples_traced() const override { return renderer_.totals().samples; }
    uint64_t rays_traced() const override { return renderer_.totals().rays; }
    uint64_t nonfinite_samples() const override { return renderer_.totals().nonfinite_samples; }
    uint32_t thread_count() const override { return renderer_.thread_count(); }
    Status mean_radiance(std::vector<float>& out) const override {
        out = renderer_.mean_radiance();
        return Status::success();
    }
    Status mean_aov(host::Aov aov, std::vector<float>& out) const override {
        out = renderer_.mean_aov(aov);
        return Status::success();
    }
    Status save_state(AccumulationState& out) const override {
        out.samples_done = renderer_.samples_done();
        out.samples = renderer_.totals().samples;
        out.rays = renderer_.totals().rays;
        out.nonfinite = renderer_.totals().nonfinite_samples;
        out.radiance = renderer_.radiance_sum();
        for (uint32_t i = 0; i < host::kAovCount; ++i) out.aovs[i] = renderer_.aov_sum(static_cast<host::Aov>(i));
        out.radiance_odd = renderer_.radiance_odd_sum();
        out.stopped_at = renderer_.stopped_at();
        out.cost_sum = renderer_.cost_sum();
        return Status::success();
    }
    Status load_state(const AccumulationState& in) override {
        cpu::PassStats totals;
        totals.samples = in.samples;
        totals.rays = in.rays;
        totals.nonfinite_samples = in.nonfinite;
        KILN_TRY(renderer_.restore(in.samples_done, totals, in.radiance, in.aovs));
        return renderer_.restore_adaptive(in.radiance_odd, in.stopped_at, in.cost_sum);
    }
    Status radiance_halves(std::vector<float>& sum, std::vector<float>& odd_sum) const override {
        sum = renderer_.radiance_sum();
        odd_sum = renderer_.radiance_odd_sum();
        return Status::success();
    }
    Status cost_sums(std::vector<uint32_t>& out) const override {
        out = renderer_.cost_sum();
        return Status::success();
    }
    Status set_stopped(const std::vector<uint32_t>& stopped_at) override {
        return renderer_.set_stopped(stopped_at);
    }
    Status stop_words(std::vector<uint32_t>& out) const override {
        out = renderer_.stopped_at();
        return Status::success();
    }

  private:
    cpu::CpuRenderer renderer_;
};

class CudaBackend final : public RenderBackend {
  public:
    Status init(const SceneView& scene, const RenderSettings& settings, const BackendOptions& o) {
        cuda::CudaRenderOptions co;
        auto on = [&](host::Aov a) { return (o.aov_mask & host::aov_bit(a)) != 0; };
        co.albedo = on(host::Aov::Albedo);
        co.normal = on(host::Aov::Normal);
        co.depth = on(host::Aov::Depth);
        co.material_id = on(host::Aov::MaterialId);
        co.metal_rough = on(host::Aov::MetalRough);
        co.bvh_heat = on(host::Aov::BvhHeat);
        co.pipeline = o.pipeline == "megakernel" ? cuda::Pipeline::Megakernel : cuda::Pipeline::Wavefront;
        co.sort = o.sort;
        co.per_class_kernels = o.per_class;
        co.hardware_textures = o.hardware_textures;
        co.wide_bvh = o.wide_bvh;
        co.wide_ordered = o.wide_ordered;
        co.trace_bvh = o.trace_bvh;
        co.regenerate = o.path_regen;
        co.spread_samples = o.spread_samples == "on"    ? cuda::SpreadSamples::On
                            : o.spread_samples == "off" ? cuda::SpreadSamples::Off
                                                        : cuda::SpreadSamples::Automatic;
        co.spread_buffer_samples = o.spread_buffer_samples;
        co.compact = o.compact;
        co.max_samples_per_wave = o.samples_per_wave;
        co.adaptive = o.adaptive;
        co.device = o.device;
        co.inject_fault = std::getenv("KILN_CUDA_FAULT_INJECT") != nullptr; // test hook, docs/kiln-render.md
        pixels_ = uint64_t{settings.width} * settings.height;
        options_ = o;
        return renderer_.init(scene, settings, co);
    }
    const char* name() const override { return "cuda"; }
    Status render_samples(uint32_t end) override { return renderer_.render_samples(end); }
    Status render_range(uint32_t first, uint32_t end) override {
        KILN_TRY(renderer_.render_range(first, end));
        ranged_samples_ += pixels_ * (end - first);
        return Status::success();
    }
    uint32_t samples_done() const override { return renderer_.samples_done(); }
    uint64_t samples_traced() const override { return renderer_.pixel_samples() + ranged_samples_; }
    uint64_t rays_traced() const override { return renderer_.rays_traced(); }
    uint64_t nonfinite_samples() const override { return 0; }
    uint32_t thread_count() const override { return 0; }
    Status mean_radiance(std::vector<float>& out) const override { return renderer_.mean_radiance(out); }
    Status mean_aov(host::Aov aov, std::vector<float>& out) const override {
        return renderer_.mean_channel(host::aov_desc(aov).name, out);
    }
    Status save_state(AccumulationState& out) const override {
        out.samples_done = renderer_.samples_done();
        out.samples = renderer_.pixel_samples();
        out.rays = renderer_.rays_traced();
        out.nonfinite = 0;
        KILN_TRY(renderer_.channel_sums("radiance", out.radiance));
        for (uint32_t i = 0; i < host::kAovCount; ++i) {
            out.aovs[i].clear();
            if (options_.aov_mask & (1u << i)) {
                KILN_TRY(renderer_.channel_sums(host::kAovDescs[i].name, out.aovs[i]));
            }
        }
        out.radiance_odd.clear();
        out.cost_sum.clear();
        out.stopped_at.clear();
        if (options_.adaptive) {
            KILN_TRY(renderer_.stop_words(out.stopped_at));
            KILN_TRY(renderer_.channel_sums("radiance_odd", out.radiance_odd));
            KILN_TRY(renderer_.cost_sums(out.cost_sum));
        }
        return Status::success();
    }
    Status load_state(const AccumulationState& in) override {
        KILN_TRY(renderer_.set_channel_sums("radiance", in.radiance));
        for (uint32_t i = 0; i < host::kAovCount; ++i) {
            const bool on = (options_.aov_mask & (1u << i)) != 0;
            if (on != !in.aovs[i].empty()) {
                return Status::error(std::string("checkpoint: AOV ") + host::kAovDescs[i].name +
                                     (on ? " is missing" : " is not enabled in this render"));
            }
            if (on) KILN_TRY(renderer_.set_channel_sums(host::kAovDescs[i].name, in.aovs[i]));
        }
        if (options_.adaptive != !in.stopped_at.empty()) {
            return Status::error(std::string("checkpoint: adaptive-sampling state ") +
                                 (options_.adaptive ? "is missing" : "given to a render without --target-noise"));
        }
        if (options_.adaptive) {
            KILN_TRY(renderer_.set_channel_sums("radiance_odd", in.radiance_odd));
            KILN_TRY(renderer_.set_cost_sums(in.cost_sum));
            KILN_TRY(renderer_.set_stopped(in.stopped_at));
        }
        return renderer_.set_progress(in.samples_done, in.rays);
    }
    Status radiance_halves(std::vector<float>& sum, std::vector<float>& odd_sum) const override {
        KILN_TRY(renderer_.channel_sums("radiance", sum));
        return renderer_.channel_sums("radiance_odd", odd_sum);
    }
    Status cost_sums(std::vector<uint32_t>& out) const override { return renderer_.cost_sums(out); }
    Status set_stopped(const std::vector<uint32_t>& stopped_at) override { return renderer_.set_stopped(stopped_at); }
    Status decide_stops(const StopRule& rule, uint32_t samples_done, uint64_t& stopped_now, bool& decided) override {
        stopped_now = 0;
        decided = options_.device_decisions;
        return decided ? renderer_.decide_stops(rule, samples_done, stopped_now) : Status::success();
    }
    Status stop_words(std::vector<uint32_t>& out) const override { return renderer_.stop_words(out); }
    void fill_stats(RenderStats& s) const override {
        s.cuda = renderer_.start_stats();
        s.stage_ms = renderer_.stage_times();
        s.pipeline = options_.pipeline;
        s.sort = options_.pipeline == "wavefront" && options_.sort;
        s.compact = options_.pipeline == "wavefront" && options_.compact;
    }

  private:
    cuda::CudaRenderer renderer_;
    uint64_t pixels_ = 0;
    uint64_t ranged_samples_ = 0; ///< pixel samples of render_range calls
    BackendOptions options_;
};

} // namespace

std::string built_backends() { return cuda::built() ? "cpu, cuda" : "cpu"; }

bool backend_resolves_to_cpu(const std::string& kind) {
    return kind == "cpu" || (kind == "auto" && cuda::device_count() == 0);
}

Status make_backend(const SceneView& scene, const RenderSettings& settings,
                    const BackendOptions& options, std::unique_ptr<RenderBackend>& out) {
    std::string why;
    const int devices = cuda::device_count(&why);
    bool use_cuda = false;
    if (options.kind == "cuda") {
        if (devices == 0) {
            return Status::error("--backend cuda: " + why + "; render on the CPU with --backend cpu (or --backend auto)");
        }
        use_cuda = true;
    } else if (options.kind == "auto") {
        use_cuda = devices > 0;
        if (options.verbose) {
            std::fprintf(stderr, "kiln-render: backend auto -> %s%s%s\n", use_cuda ? "cuda" : "cpu",
                         use_cuda ? "" : " (", use_cuda ? "" : (why + ")").c_str());
        }
    } else if (options.kind != "cpu") {
        return Status::error("unknown backend " + options.kind);
    }
    if (use_cuda) {
        auto b = std::make_unique<CudaBackend>();
        KILN_TRY(b->init(scene, settings, options));
        out = std::move(b);
    } else {
        auto b = std::make_unique<CpuBackend>();
        KILN_TRY(b->init(scene, settings, options));
        out = std::move(b);
    }
    return Status::success();
}

} // namespace kiln::app
