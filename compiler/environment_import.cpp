#include "compiler/environment_import.h"

#include "compiler/image_decode.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

namespace kiln::compiler {

namespace {

constexpr double kPiD = 3.14159265358979323846;

double luminance(const float* c) {
    return 0.2126 * double(c[0]) + 0.7152 * double(c[1]) + 0.0722 * double(c[2]);
}

size_t align_up(size_t v, size_t a) { return (v + a - 1) / a * a; }

/// Area average of `src` (sw x sh RGB) into dw x dh: each output texel averages the source texels
/// whose index range maps onto it (exact 2x2 boxes for even sizes).
std::vector<float> downsample(const std::vector<float>& src, uint32_t sw, uint32_t sh, uint32_t dw, uint32_t dh) {
    std::vector<float> dst(size_t{dw} * dh * 3u, 0.0f);
    for (uint32_t y = 0; y < dh; ++y) {
        const uint32_t y0 = static_cast<uint32_t>(uint64_t{y} * sh / dh);
        const uint32_t y1 = std::max(y0 + 1u, static_cast<uint32_t>(uint64_t{y + 1u} * sh / dh));
        for (uint32_t x = 0; x < dw; ++x) {
            const uint32_t x0 = static_cast<uint32_t>(uint64_t{x} * sw / dw);
            const uint32_t x1 = std::max(x0 + 1u, static_cast<uint32_t>(uint64_t{x + 1u} * sw / dw));
            double sum[3] = {0.0, 0.0, 0.0};
            for (uint32_t yy = y0; yy < y1; ++yy)
                for (uint32_t xx = x0; xx < x1; ++xx)
                    for (int c = 0; c < 3; ++c) sum[c] += double(src[(size_t{yy} * sw + xx) * 3u + c]);
            const double n = double(y1 - y0) * double(x1 - x0);
            for (int c = 0; c < 3; ++c) dst[(size_t{y} * dw + x) * 3u + c] = static_cast<float>(sum[c] / n);
        }
    }
    return dst;
}

} // namespace

Status load_environment_image(const std::string& path, EnvironmentIR& out, std::vector<std::string>* warnings) {
    uint32_t width = 0, height = 0;
    int channels = 0;
    std::vector<float> raw;
    KILN_TRY(decode_float_image(path, "environment map", width, height, channels, raw));
    const size_t texels = size_t{width} * height;
    out.width = width;
    out.height = height;
    out.texels.resize(texels * 3u);
    size_t clamped = 0;
    for (size_t i = 0; i < texels; ++i) {
        const float* s = raw.data() + i * size_t(channels);
        for (int c = 0; c < 3; ++c) {
            float v = channels >= 3 ? s[c] : s[0];
            if (!(v >= 0.0f) || !std::isfinite(v)) {
                v = 0.0f;
                ++clamped;
            }
            out.texels[i * 3u + size_t(c)] = v;
        }
    }
    if (clamped > 0 && warnings != nullptr) {
        warnings->push_back(path + ": " + std::to_string(clamped) + " negative or non-finite texel values set to 0");
    }
    out.name = std::filesystem::path(path).stem().string();
    out.source_file = path;
    return Status::success();
}

void environment_rotation(float x_degrees, float y_degrees, float z_degrees, float out[9]) {
    const double ax = double(x_degrees) * kPiD / 180.0, ay = double(y_degrees) * kPiD / 180.0,
                 az = double(z_degrees) * kPiD / 180.0;
    const double cx = std::cos(ax), sx = std::sin(ax), cy = std::cos(ay), sy = std::sin(ay);
    const double cz = std::cos(az), sz = std::sin(az);
    const double rx[9] = {1, 0, 0, 0, cx, -sx, 0, sx, cx};
    const double ry[9] = {cy, 0, sy, 0, 1, 0, -sy, 0, cy};
    const double rz[9] = {cz, -sz, 0, sz, cz, 0, 0, 0, 1};
    double t[9], r[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            t[3 * i + j] = 0.0;
            for (int k = 0; k < 3; ++k) t[3 * i + j] += rx[3 * i + k] * ry[3 * k + j];
        }
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            r[3 * i + j] = 0.0;
            for (int k = 0; k < 3; ++k) r[3 * i + j] += t[3 * i + k] * rz[3 * k + j];
        }
    for (int i = 0; i < 9; ++i) out[i] = static_cast<float>(r[i]);
}

double build_cdf(const std::vector<double>& weights, float* cdf) {
    const size_t n = weights.size();
    double total = 0.0;
    for (double w : weights) total += w;
    cdf[0] = 0.0f;
    if (!(total > 0.0)) {
        for (size_t i = 1; i <= n; ++i) cdf[i] = static_cast<float>(double(i) / double(n));
    } else {
        double running = 0.0;
        for (size_t i = 0; i < n; ++i) {
            running += weights[i];
            cdf[i + 1] = std::max(cdf[i], static_cast<float>(running / total));
        }
    }
    cdf[n] = 1.0f;
    return total;
}

Status bake_environment(const EnvironmentIR& env, BakedEnvironment& out) {
    if (env.width == 0 || env.height == 0 || env.texels.size() != size_t{env.width} * env.height * 3u) {
        return Status::error(env.source_file + ": environment map has no texels");
    }
    out = BakedEnvironment{};
    format::EnvironmentMap& m = out.map;
    m.width = env.width;
    m.height = env.height;
    m.intensity = env.intensity;
    std::memcpy(m.world_from_env, env.world_from_env, sizeof(m.world_from_env));
    m.flags = env.scene_default ? format::kEnvironmentDefault : 0u;

    // Mip chain down to 1x1 (capped at kMaxMipLevels).
    std::vector<float> level = env.texels;
    uint32_t w = env.width, h = env.height;
    for (uint32_t l = 0; l < format::kMaxMipLevels; ++l) {
        const size_t offset = align_up(out.bytes.size(), format::kMipAlignment);
        out.bytes.resize(offset + level.size() * sizeof(float), 0);
        std::memcpy(out.bytes.data() + offset, level.data(), level.size() * sizeof(float));
        m.mip_offsets[l] = offset;
        m.mip_count = l + 1u;
        if (w == 1 && h == 1) break;
        const uint32_t nw = std::max(1u, w >> 1), nh = std::max(1u, h >> 1);
        level = downsample(level, w, h, nw, nh);
        w = nw;
        h = nh;
    }

    // Sampling tables over level 0: weights luminance * sin(theta) per texel.
    const uint32_t W = env.width, H = env.height;
    std::vector<float> conditional(size_t{H} * (W + 1u));
    std::vector<double> row_sums(H), row(W);
    double integral = 0.0;
    for (uint32_t y = 0; y < H; ++y) {
        const double sin_theta = std::sin(kPiD * (y + 0.5) / H);
        for (uint32_t x = 0; x < W; ++x) {
            row[x] = luminance(&env.texels[(size_t{y} * W + x) * 3u]) * sin_theta;
        }
        row_sums[y] = build_cdf(row, &conditional[size_t{y} * (W + 1u)]);
        integral += row_sums[y];
    }
    std::vector<float> marginal(H + 1u);
    build_cdf(row_sums, marginal.data());
    // Integral of luminance over the sphere: each texel covers (2 pi / W)(pi / H) sin(theta) sr.
    m.luminance_integral = static_cast<float>(integral * (2.0 * kPiD / W) * (kPiD / H) * double(env.intensity));

    size_t offset = align_up(out.bytes.size(), format::kMipAlignment);
    out.bytes.resize(offset + marginal.size() * sizeof(float), 0);
    std::memcpy(out.bytes.data() + offset, marginal.data(), marginal.size() * sizeof(float));
    m.marginal_offset = offset;
    offset = align_up(out.bytes.size(), format::kMipAlignment);
    out.bytes.resize(offset + conditional.size() * sizeof(float), 0);
    std::memcpy(out.bytes.data() + offset, conditional.data(), conditional.size() * sizeof(float));
    m.conditional_offset = offset;
    out.bytes.resize(align_up(out.bytes.size(), format::kMipAlignment), 0);
    return Status::success();
}

} // namespace kiln::compiler
