#include "runtime/app/accumulation.h"

#include "runtime/core/adaptive.h"

#include <algorithm>
#include <string>

namespace kiln::app {

namespace {

Status add_buffer(const std::vector<float>& in, bool first, bool by_max, const char* what,
                  std::vector<double>& sum) {
    if (first) {
        sum.assign(in.begin(), in.end());
        return Status::success();
    }
    if (in.size() != sum.size()) {
        return Status::error(std::string("combining renders: ") + what + " has " + std::to_string(in.size()) +
                             " floats, the first part had " + std::to_string(sum.size()));
    }
    if (by_max) {
        for (size_t i = 0; i < in.size(); ++i) sum[i] = std::max(sum[i], static_cast<double>(in[i]));
    } else {
        for (size_t i = 0; i < in.size(); ++i) sum[i] += static_cast<double>(in[i]);
    }
    return Status::success();
}

void to_float(const std::vector<double>& in, std::vector<float>& out) {
    out.resize(in.size());
    for (size_t i = 0; i < in.size(); ++i) out[i] = static_cast<float>(in[i]);
}

void scale(const std::vector<float>& sum, uint32_t samples, std::vector<float>& out) {
    out = sum;
    if (samples == 0) {
        std::fill(out.begin(), out.end(), 0.0f);
        return;
    }
    const float inv = 1.0f / static_cast<float>(samples);
    for (float& v : out) v *= inv;
}

} // namespace

Status StateSum::add(const AccumulationState& part) {
    const bool first = parts_ == 0;
    KILN_TRY(add_buffer(part.radiance, first, false, "radiance", radiance_));
    for (uint32_t i = 0; i < host::kAovCount; ++i) {
        const bool by_max = static_cast<host::Aov>(i) == host::Aov::MaterialId;
        KILN_TRY(add_buffer(part.aovs[i], first, by_max, host::kAovDescs[i].name, aovs_[i]));
    }
    samples_ += part.samples;
    rays_ += part.rays;
    nonfinite_ += part.nonfinite;
    ++parts_;
    return Status::success();
}

void StateSum::result(uint32_t samples_done, AccumulationState& out) const {
    out.samples_done = samples_done;
    out.samples = samples_;
    out.rays = rays_;
    out.nonfinite = nonfinite_;
    to_float(radiance_, out.radiance);
    for (uint32_t i = 0; i < host::kAovCount; ++i) to_float(aovs_[i], out.aovs[i]);
}

void state_mean_radiance(const AccumulationState& state, std::vector<float>& out) {
    scale(state.radiance, state.samples_done, out);
}

void state_mean_aov(const AccumulationState& state, host::Aov aov, std::vector<float>& out) {
    if (aov == host::Aov::Spp) { // counts, not sums: every pixel has samples_done unless stopped
        const size_t pixels = state.radiance.size() / 3;
        const uint32_t* stop = state.stopped_at.size() == pixels ? state.stopped_at.data() : nullptr;
        out.resize(pixels);
        for (size_t p = 0; p < pixels; ++p) out[p] = static_cast<float>(pixel_sample_count(stop, p, state.samples_done));
        return;
    }
    const std::vector<float>& sum = state.aovs[static_cast<uint32_t>(aov)];
    if (aov == host::Aov::MaterialId) {
        out = sum;
        return;
    }
    scale(sum, state.samples_done, out);
}

} // namespace kiln::app
