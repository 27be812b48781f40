#include "bench/bvh/chart.h"

#include "runtime/image/image_writer.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cctype>
#include <cstdint>
#include <fstream>
#include <vector>

namespace kiln::bench {
namespace {

/// 5x7 glyphs, one byte per row (bit 4 = leftmost column), for the characters the chart prints.
struct Glyph {
    char c;
    std::array<uint8_t, 7> rows;
};
constexpr Glyph kFont[] = {
    {'A', {14, 17, 17, 31, 17, 17, 17}}, {'B', {30, 17, 17, 30, 17, 17, 30}}, {'C', {14, 17, 16, 16, 16, 17, 14}},
    {'D', {30, 17, 17, 17, 17, 17, 30}}, {'E', {31, 16, 16, 30, 16, 16, 31}}, {'F', {31, 16, 16, 30, 16, 16, 16}},
    {'G', {14, 17, 16, 23, 17, 17, 15}}, {'H', {17, 17, 17, 31, 17, 17, 17}}, {'I', {14, 4, 4, 4, 4, 4, 14}},
    {'J', {7, 2, 2, 2, 2, 18, 12}},      {'K', {17, 18, 20, 24, 20, 18, 17}}, {'L', {16, 16, 16, 16, 16, 16, 31}},
    {'M', {17, 27, 21, 21, 17, 17, 17}}, {'N', {17, 17, 25, 21, 19, 17, 17}}, {'O', {14, 17, 17, 17, 17, 17, 14}},
    {'P', {30, 17, 17, 30, 16, 16, 16}}, {'Q', {14, 17, 17, 17, 21, 18, 13}}, {'R', {30, 17, 17, 30, 20, 18, 17}},
    {'S', {15, 16, 16, 14, 1, 1, 30}},   {'T', {31, 4, 4, 4, 4, 4, 4}},       {'U', {17, 17, 17, 17, 17, 17, 14}},
    {'V', {17, 17, 17, 17, 17, 10, 4}},  {'W', {17, 17, 17, 21, 21, 21, 10}}, {'X', {17, 17, 10, 4, 10, 17, 17}},
    {'Y', {17, 17, 10, 4, 4, 4, 4}},     {'Z', {31, 1, 2, 4, 8, 16, 31}},     {'0', {14, 17, 19, 21, 25, 17, 14}},
    {'1', {4, 12, 4, 4, 4, 4, 14}},      {'2', {14, 17, 1, 2, 4, 8, 31}},     {'3', {31, 2, 4, 2, 1, 17, 14}},
    {'4', {2, 6, 10, 18, 31, 2, 2}},     {'5', {31, 16, 30, 1, 1, 17, 14}},   {'6', {6, 8, 16, 30, 17, 17, 14}},
    {'7', {31, 1, 2, 4, 8, 8, 8}},       {'8', {14, 17, 17, 14, 17, 17, 14}}, {'9', {14, 17, 17, 15, 1, 2, 12}},
    {'.', {0, 0, 0, 0, 0, 12, 12}},      {'-', {0, 0, 0, 31, 0, 0, 0}},       {'_', {0, 0, 0, 0, 0, 0, 31}},
    {'/', {1, 1, 2, 4, 8, 16, 16}},      {'(', {2, 4, 8, 8, 8, 4, 2}},        {')', {8, 4, 2, 2, 2, 4, 8}},
    {'=', {0, 0, 31, 0, 31, 0, 0}},      {'*', {0, 4, 21, 14, 21, 4, 0}},     {'\'', {4, 4, 8, 0, 0, 0, 0}},
    {':', {0, 12, 12, 0, 12, 12, 0}},    {',', {0, 0, 0, 0, 12, 4, 8}},       {' ', {0, 0, 0, 0, 0, 0, 0}},
};

struct Canvas {
    uint32_t w, h;
    std::vector<uint8_t> rgb;
    Canvas(uint32_t width, uint32_t height) : w(width), h(height), rgb(3ull * width * height, 255) {}
    void fill(int x0, int y0, int x1, int y1, std::array<uint8_t, 3> c) {
        for (int y = std::max(0, y0); y < std::min<int>(static_cast<int>(h), y1); ++y) {
            for (int x = std::max(0, x0); x < std::min<int>(static_cast<int>(w), x1); ++x) {
                for (int k = 0; k < 3; ++k) rgb[3 * (static_cast<size_t>(y) * w + static_cast<size_t>(x)) + static_cast<size_t>(k)] = c[static_cast<size_t>(k)];
            }
        }
    }
    /// Text at (x, y) top-left, `scale` pixels per font pixel; lower case drawn as upper case.
    void text(int x, int y, const std::string& s, int scale = 1, std::array<uint8_t, 3> c = {0, 0, 0}) {
        for (char ch : s) {
            const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
            for (const Glyph& g : kFont) {
                if (g.c != u) continue;
                for (int r = 0; r < 7; ++r) {
                    for (int col = 0; col < 5; ++col) {
                        if ((g.rows[static_cast<size_t>(r)] >> (4 - col)) & 1) {
                            fill(x + col * scale, y + r * scale, x + (col + 1) * scale, y + (r + 1) * scale, c);
                        }
                    }
                }
            }
            x += 6 * scale;
        }
    }
};

std::string fmt(double v, int digits) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
    return buf;
}

} // namespace

Status write_chart(const std::string& json_path, const std::string& png_path) {
    std::ifstream in(json_path);
    if (!in) return Status::error("chart: cannot read " + json_path);
    const nlohmann::json doc = nlohmann::json::parse(in, nullptr, false);
    if (doc.is_discarded() || !doc.contains("inputs")) return Status::error("chart: not a bench/bvh result: " + json_path);
    const std::vector<std::string> builders = {"kiln-binned", "kiln-sweep", "kiln-sbvh", "embree-tree-high",
                                               "embree-tree-medium", "embree-scene-high", "embree-scene-medium"};
    const std::array<uint8_t, 3> colours[] = {{31, 119, 180}, {100, 170, 230}, {23, 60, 110}, {214, 39, 40},
                                              {255, 152, 150}, {148, 103, 189}, {197, 176, 213}};
    const auto& inputs = doc["inputs"];
    const int n = static_cast<int>(inputs.size());
    constexpr int kBar = 9, kGap = 14, kLeft = 250, kPanel = 260, kTop = 70;
    const int group = static_cast<int>(builders.size()) * kBar + kGap;
    const int panel_w = 2 * kPanel + 120;
    Canvas cv(static_cast<uint32_t>(kLeft + panel_w + 20), static_cast<uint32_t>(kTop + n * group + 60));
    cv.text(10, 10, "bench/bvh: Kiln vs Embree  " + doc.value("date", std::string()) + "  " +
                        doc.value("commit", std::string()), 2);
    cv.text(10, 34, "left: SAH cost (C_t = C_i = 1, lower is better)   right: build M tris/s (higher is better)", 1);
    double max_sah = 0.0, max_rate = 0.0;
    for (const auto& input : inputs) {
        for (const auto& r : input["rows"]) {
            if (r["sah_cost"].is_number()) max_sah = std::max(max_sah, r["sah_cost"].get<double>());
            max_rate = std::max(max_rate, 1e-6 * r["triangles_per_second"].get<double>());
        }
    }
    if (max_sah <= 0.0) max_sah = 1.0;
    if (max_rate <= 0.0) max_rate = 1.0;
    const int sah_x = kLeft, rate_x = kLeft + kPanel + 100;
    for (int i = 0; i < n; ++i) {
        const auto& input = inputs[static_cast<size_t>(i)];
        const int y0 = kTop + i * group;
        cv.text(10, y0 + 2, input["input"].get<std::string>(), 1);
        cv.text(10, y0 + 14, fmt(1e-6 * input["triangles"].get<double>(), 2) + " M tris", 1, {90, 90, 90});
        for (size_t b = 0; b < builders.size(); ++b) {
            const int y = y0 + static_cast<int>(b) * kBar;
            for (const auto& r : input["rows"]) {
                if (r["builder"] != builders[b]) continue;
                if (r["sah_cost"].is_number()) {
                    const double v = r["sah_cost"].get<double>();
                    const int len = static_cast<int>(kPanel * v / max_sah);
                    cv.fill(sah_x, y, sah_x + len, y + kBar - 1, colours[b]);
                    cv.text(sah_x + len + 3, y + 1, fmt(v, 1), 1, {60, 60, 60});
                }
                const double rate = 1e-6 * r["triangles_per_second"].get<double>();
                const int len = static_cast<int>(kPanel * rate / max_rate);
                cv.fill(rate_x, y, rate_x + std::max(len, 1), y + kBar - 1, colours[b]);
                cv.text(rate_x + len + 3, y + 1, fmt(rate, 2), 1, {60, 60, 60});
            }
        }
        cv.fill(sah_x - 1, y0, sah_x, y0 + group - kGap, {0, 0, 0});
        cv.fill(rate_x - 1, y0, rate_x, y0 + group - kGap, {0, 0, 0});
    }
    // Legend.
    const int ly = kTop + n * group + 10;
    int lx = 10;
    for (size_t b = 0; b < builders.size(); ++b) {
        cv.fill(lx, ly, lx + 10, ly + 10, colours[b]);
        cv.text(lx + 14, ly + 2, builders[b], 1);
        lx += 14 + 6 * static_cast<int>(builders[b].size()) + 16;
    }
    cv.text(10, ly + 20, "embree-tree-*: rtcBuildBVH binary trees in Kiln's layout; embree-scene-*: rtcCommitScene (BVH4, no SAH)", 1, {90, 90, 90});
    return image::write_png8(png_path, cv.w, cv.h, 3, cv.rgb);
}

} // namespace kiln::bench
