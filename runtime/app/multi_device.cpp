#include "runtime/app/multi_device.h"

#include "runtime/cuda/cuda_renderer.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <thread>

namespace kiln::app {

MultiDeviceBackend::MultiDeviceBackend(std::vector<std::unique_ptr<RenderBackend>> devices,
                                       uint32_t batches_per_device)
    : devices_(std::move(devices)), batches_(devices_.size(), 0),
      batches_per_device_(std::max(1u, batches_per_device)) {}

Status MultiDeviceBackend::render_range(uint32_t first, uint32_t end) {
    if (end < first) return Status::error("multi-device render: reversed sample range");
    if (end == first) return Status::success();
    const uint32_t n = static_cast<uint32_t>(devices_.size());
    const uint64_t count = end - first;
    const uint32_t batch = static_cast<uint32_t>(
        std::max<uint64_t>(1, (count + uint64_t{n} * batches_per_device_ - 1) / (uint64_t{n} * batches_per_device_)));
    // Batches go out in increasing order, so each device adds its samples in index order.
    std::mutex mutex;
    uint32_t next = first;
    std::vector<Status> status(n, Status::success());
    std::atomic_bool failed{false};
    auto work = [&](uint32_t d) {
        for (;;) {
            uint32_t s0 = 0, s1 = 0;
            {
                const std::lock_guard<std::mutex> lock(mutex);
                if (next >= end || failed.load()) return;
                s0 = next;
                s1 = static_cast<uint32_t>(std::min<uint64_t>(end, uint64_t{next} + batch));
                next = s1;
            }
            if (Status s = devices_[d]->render_range(s0, s1); !s.ok()) {
                status[d] = Status::error("device " + std::to_string(d) + ": " + s.message());
                failed.store(true);
                return;
            }
            ++batches_[d];
        }
    };
    std::vector<std::thread> threads;
    threads.reserve(n - 1);
    for (uint32_t d = 1; d < n; ++d) threads.emplace_back(work, d);
    work(0);
    for (std::thread& t : threads) t.join();
    for (const Status& s : status) {
        if (!s.ok()) return s;
    }
    return Status::success();
}

Status MultiDeviceBackend::render_samples(uint32_t end) {
    if (end < samples_done_) return Status::error("multi-device render: samples already rendered");
    KILN_TRY(render_range(samples_done_, end));
    samples_done_ = end;
    return Status::success();
}

uint64_t MultiDeviceBackend::samples_traced() const {
    uint64_t n = have_base_ ? base_.samples : 0;
    for (const auto& d : devices_) n += d->samples_traced();
    return n;
}

uint64_t MultiDeviceBackend::rays_traced() const {
    uint64_t n = have_base_ ? base_.rays : 0;
    for (const auto& d : devices_) n += d->rays_traced();
    return n;
}

uint64_t MultiDeviceBackend::nonfinite_samples() const {
    uint64_t n = have_base_ ? base_.nonfinite : 0;
    for (const auto& d : devices_) n += d->nonfinite_samples();
    return n;
}

uint32_t MultiDeviceBackend::thread_count() const {
    uint32_t n = 0;
    for (const auto& d : devices_) n += d->thread_count();
    return n;
}

Status MultiDeviceBackend::save_state(AccumulationState& out) const {
    StateSum sum;
    if (have_base_) KILN_TRY(sum.add(base_));
    AccumulationState part;
    for (const auto& d : devices_) {
        KILN_TRY(d->save_state(part));
        KILN_TRY(sum.add(part));
    }
    sum.result(samples_done_, out);
    return Status::success();
}

Status MultiDeviceBackend::load_state(const AccumulationState& in) {
    if (samples_done_ != 0 || have_base_) return Status::error("multi-device render: load_state after rendering");
    base_ = in;
    have_base_ = true;
    samples_done_ = in.samples_done;
    return Status::success();
}

Status MultiDeviceBackend::mean_radiance(std::vector<float>& out) const {
    AccumulationState state;
    KILN_TRY(save_state(state));
    state_mean_radiance(state, out);
    return Status::success();
}

Status MultiDeviceBackend::mean_aov(host::Aov aov, std::vector<float>& out) const {
    AccumulationState state;
    KILN_TRY(save_state(state));
    state_mean_aov(state, aov, out);
    return Status::success();
}

Status parse_gpu_count(const std::string& text, int available, uint32_t& count) {
    count = 0;
    if (available <= 0) return Status::error("--gpus " + text + ": no usable CUDA device");
    if (text == "all") {
        count = static_cast<uint32_t>(available);
        return Status::success();
    }
    char* end = nullptr;
    const unsigned long n = std::strtoul(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || n == 0) {
        return Status::error("--gpus: expected all or a positive count, got '" + text + "'");
    }
    if (n > static_cast<unsigned long>(available)) {
        return Status::error("--gpus " + text + ": only " + std::to_string(available) + " CUDA device" +
                             (available == 1 ? "" : "s") + " here");
    }
    count = static_cast<uint32_t>(n);
    return Status::success();
}

Status make_multi_device_backend(const SceneView& scene, const RenderSettings& settings,
                                 const BackendOptions& options, const std::string& gpus,
                                 std::unique_ptr<RenderBackend>& out) {
    if (options.kind == "cpu") return Status::error("--gpus needs the CUDA backend (not --backend cpu)");
    std::string why;
    const int available = cuda::device_count(&why);
    if (available == 0) return Status::error("--gpus " + gpus + ": no usable CUDA device (" + why + "); render on the CPU without --gpus");
    uint32_t count = 0;
    KILN_TRY(parse_gpu_count(gpus, available, count));
    std::vector<std::unique_ptr<RenderBackend>> devices(count);
    std::vector<Status> status(count, Status::success());
    std::vector<std::thread> threads;
    for (uint32_t d = 0; d < count; ++d) {
        threads.emplace_back([&, d] {
            BackendOptions o = options;
            o.kind = "cuda";
            o.device = static_cast<int>(d);
            o.verbose = false;
            status[d] = make_backend(scene, settings, o, devices[d]);
        });
    }
    for (std::thread& t : threads) t.join();
    for (uint32_t d = 0; d < count; ++d) {
        if (!status[d].ok()) return Status::error("CUDA device " + std::to_string(d) + ": " + status[d].message());
    }
    if (options.verbose) std::fprintf(stderr, "kiln-render: rendering on %u CUDA devices\n", count);
    out = std::make_unique<MultiDeviceBackend>(std::move(devices));
    return Status::success();
}

} // namespace kiln::app
