/// Validation of the environment-map and light-sampling sections (format 1.2, issue 6): the
/// EnvironmentMap records against the EnvironmentData bytes, and the LightSampling alias table
/// against Lights. Linear in the section sizes; never reads outside a section.

#include "format/validate.h"

#include <cmath>
#include <cstring>
#include <string>

namespace kiln::format {

namespace {

template <class T> std::span<const T> typed_section(const SectionViews& views, SectionKind kind) {
    const std::span<const uint8_t>* bytes = views.find(kind);
    if (bytes == nullptr) return {};
    return {reinterpret_cast<const T*>(bytes->data()), bytes->size() / sizeof(T)};
}

bool string_ok(std::span<const uint8_t> strings, uint32_t id) {
    if (id == kNone) return true;
    return id < strings.size() && (id == 0 || strings[id - 1] == 0);
}

/// True when [offset, offset + bytes) lies inside a blob of `size` bytes.
bool inside(uint64_t offset, uint64_t bytes, uint64_t size) { return offset <= size && bytes <= size - offset; }

float read_float(std::span<const uint8_t> data, uint64_t offset) {
    float v;
    std::memcpy(&v, data.data() + offset, sizeof(v));
    return v;
}

/// A CDF of `n + 1` floats at `offset`: finite, starts at 0, never decreases, ends at exactly 1.
bool cdf_ok(std::span<const uint8_t> data, uint64_t offset, uint64_t n) {
    if (read_float(data, offset) != 0.0f) return false;
    float previous = 0.0f;
    for (uint64_t i = 1; i <= n; ++i) {
        const float v = read_float(data, offset + i * sizeof(float));
        if (!std::isfinite(v) || v < previous) return false;
        previous = v;
    }
    return previous == 1.0f;
}

Status check_environment(const std::string& name, size_t i, const EnvironmentMap& e,
                         std::span<const uint8_t> data, std::span<const uint8_t> strings) {
    const std::string where = name + ": Environments[" + std::to_string(i) + "]: ";
    auto fail = [&](const std::string& what) { return Status::error(where + what); };
    if (e.width == 0 || e.height == 0 || e.width > 65536 || e.height > 65536) {
        return fail("size " + std::to_string(e.width) + "x" + std::to_string(e.height) + " out of range [1, 65536]");
    }
    uint32_t full_chain = 1;
    while (mip_extent(e.width, full_chain - 1) > 1 || mip_extent(e.height, full_chain - 1) > 1) ++full_chain;
    if (e.mip_count == 0 || e.mip_count > kMaxMipLevels || e.mip_count > full_chain) {
        return fail("mip_count " + std::to_string(e.mip_count) + " out of range");
    }
    if ((e.flags & ~static_cast<uint32_t>(kEnvironmentDefault)) != 0) return fail("unknown flag bits");
    if (!string_ok(strings, e.name) || !string_ok(strings, e.source_file)) return fail("string id out of range");
    if (!std::isfinite(e.intensity) || e.intensity < 0.0f) return fail("intensity must be finite and >= 0");
    if (!(e.select_probability >= 0.0f && e.select_probability <= 1.0f)) return fail("select_probability outside [0, 1]");
    if (!std::isfinite(e.luminance_integral) || e.luminance_integral < 0.0f) return fail("bad luminance_integral");
    for (float v : e.world_from_env) {
        if (!std::isfinite(v)) return fail("non-finite rotation");
    }
    // Orthonormal rows (to float precision): the runtime inverts the rotation by transposing it.
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            const float d = e.world_from_env[3 * r] * e.world_from_env[3 * c] +
                            e.world_from_env[3 * r + 1] * e.world_from_env[3 * c + 1] +
                            e.world_from_env[3 * r + 2] * e.world_from_env[3 * c + 2];
            if (std::fabs(d - (r == c ? 1.0f : 0.0f)) > 1e-4f) return fail("world_from_env is not a rotation");
        }
    }
    for (uint32_t l = 0; l < kMaxMipLevels; ++l) {
        const uint64_t offset = e.mip_offsets[l];
        if (l >= e.mip_count) {
            if (offset != 0) return fail("unused mip level " + std::to_string(l) + " has an offset");
            continue;
        }
        const uint64_t bytes = uint64_t{mip_extent(e.width, l)} * mip_extent(e.height, l) * 12u;
        if (offset % kMipAlignment != 0) return fail("mip level " + std::to_string(l) + " offset not 16-byte aligned");
        if (!inside(offset, bytes, data.size())) {
            return fail("mip level " + std::to_string(l) + " bytes [" + std::to_string(offset) + ", +" +
                        std::to_string(bytes) + ") outside EnvironmentData (" + std::to_string(data.size()) + " bytes)");
        }
        for (uint64_t k = 0; k < bytes; k += sizeof(float)) {
            const float v = read_float(data, offset + k);
            if (!std::isfinite(v) || v < 0.0f) return fail("mip level " + std::to_string(l) + " has a negative or non-finite texel");
        }
    }
    const uint64_t marginal_bytes = (uint64_t{e.height} + 1u) * sizeof(float);
    const uint64_t conditional_bytes = uint64_t{e.height} * (uint64_t{e.width} + 1u) * sizeof(float);
    if (e.marginal_offset % kMipAlignment != 0 || !inside(e.marginal_offset, marginal_bytes, data.size())) {
        return fail("marginal CDF outside EnvironmentData or misaligned");
    }
    if (e.conditional_offset % kMipAlignment != 0 || !inside(e.conditional_offset, conditional_bytes, data.size())) {
        return fail("conditional CDFs outside EnvironmentData or misaligned");
    }
    if (!cdf_ok(data, e.marginal_offset, e.height)) {
        return fail("marginal CDF does not start at 0, rise monotonically and end at 1");
    }
    for (uint32_t row = 0; row < e.height; ++row) {
        const uint64_t offset = e.conditional_offset + uint64_t{row} * (uint64_t{e.width} + 1u) * sizeof(float);
        if (!cdf_ok(data, offset, e.width)) {
            return fail("conditional CDF of row " + std::to_string(row) + " does not start at 0, rise monotonically and end at 1");
        }
    }
    return Status::success();
}

Status check_light_sampling(const std::string& name, std::span<const LightAlias> table,
                            std::span<const Light> lights) {
    auto fail = [&](const std::string& where, const std::string& what) {
        return Status::error(name + ": " + where + ": " + what);
    };
    if (table.size() != lights.size()) {
        return fail("LightSampling", std::to_string(table.size()) + " entries for " + std::to_string(lights.size()) + " lights");
    }
    double pmf_sum = 0.0;
    for (size_t i = 0; i < table.size(); ++i) {
        const LightAlias& a = table[i];
        const std::string where = "LightSampling[" + std::to_string(i) + "]";
        if (!(a.threshold >= 0.0f && a.threshold <= 1.0f)) return fail(where, "threshold outside [0, 1]");
        if (a.alias >= table.size()) return fail(where, "alias " + std::to_string(a.alias) + " out of range");
        if (!(a.pmf >= 0.0f && a.pmf <= 1.0f)) return fail(where, "pmf outside [0, 1]");
        pmf_sum += double(a.pmf);
        // The runtime finds a light by binary search over (kind, index).
        if (i > 0) {
            const Light& p = lights[i - 1];
            const Light& l = lights[i];
            if (l.kind < p.kind || (l.kind == p.kind && l.index <= p.index)) {
                return fail("Lights[" + std::to_string(i) + "]", "not sorted by (kind, index) (required with LightSampling)");
            }
        }
    }
    if (!table.empty() && std::fabs(pmf_sum - 1.0) > 1e-3) return fail("LightSampling", "pmfs do not sum to 1");
    return Status::success();
}

} // namespace

Status validate_environment_sections(const SectionViews& views, const std::string& name) {
    const std::span<const uint8_t>* strings = views.find(SectionKind::StringTable);
    const std::span<const uint8_t> string_bytes = strings == nullptr ? std::span<const uint8_t>{} : *strings;
    const auto envs = typed_section<EnvironmentMap>(views, SectionKind::Environments);
    const std::span<const uint8_t>* data = views.find(SectionKind::EnvironmentData);
    const std::span<const uint8_t> data_bytes = data == nullptr ? std::span<const uint8_t>{} : *data;
    if (envs.size() > 0xffffu) return Status::error(name + ": Environments: more than 65535 maps");
    uint32_t defaults = 0;
    for (size_t i = 0; i < envs.size(); ++i) {
        KILN_TRY(check_environment(name, i, envs[i], data_bytes, string_bytes));
        if ((envs[i].flags & kEnvironmentDefault) != 0) ++defaults;
    }
    if (defaults > 1) return Status::error(name + ": Environments: more than one map flagged default");
    if (const auto* table = views.find(SectionKind::LightSampling); table != nullptr) {
        KILN_TRY(check_light_sampling(name, typed_section<LightAlias>(views, SectionKind::LightSampling),
                                      typed_section<Light>(views, SectionKind::Lights)));
    }
    return Status::success();
}

} // namespace kiln::format
