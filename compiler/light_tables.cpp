#include "compiler/light_tables.h"

#include <algorithm>
#include <cmath>

namespace kiln::compiler {

std::vector<format::LightAlias> build_alias_table(std::span<const float> weights) {
    const size_t n = weights.size();
    std::vector<format::LightAlias> table(n);
    if (n == 0) return table;
    double total = 0.0;
    for (float w : weights) total += w > 0.0f && std::isfinite(w) ? double(w) : 0.0;
    std::vector<double> scaled(n);
    for (size_t i = 0; i < n; ++i) {
        const double w = weights[i] > 0.0f && std::isfinite(weights[i]) ? double(weights[i]) : 0.0;
        const double p = total > 0.0 ? w / total : 1.0 / double(n);
        table[i].pmf = static_cast<float>(p);
        table[i].alias = static_cast<uint32_t>(i);
        scaled[i] = p * double(n);
    }
    // Vose: columns below 1 are topped up from columns above 1.
    std::vector<uint32_t> small, large;
    for (size_t i = 0; i < n; ++i) (scaled[i] < 1.0 ? small : large).push_back(static_cast<uint32_t>(i));
    while (!small.empty() && !large.empty()) {
        const uint32_t s = small.back();
        small.pop_back();
        const uint32_t l = large.back();
        table[s].threshold = static_cast<float>(scaled[s]);
        table[s].alias = l;
        scaled[l] = (scaled[l] + scaled[s]) - 1.0;
        if (scaled[l] < 1.0) {
            large.pop_back();
            small.push_back(l);
        }
    }
    // What is left is 1 up to rounding.
    for (uint32_t i : large) table[i].threshold = 1.0f;
    for (uint32_t i : small) table[i].threshold = 1.0f;
    for (format::LightAlias& a : table) a.threshold = std::clamp(a.threshold, 0.0f, 1.0f);
    return table;
}

float environment_select_probability(float luminance_integral, float light_power, const float lo[3], const float hi[3]) {
    if (!(light_power > 0.0f)) return 1.0f;
    if (!(luminance_integral > 0.0f)) return 0.0f;
    double r2 = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double e = 0.5 * (double(hi[k]) - double(lo[k]));
        r2 += e * e;
    }
    const double env_power = double(luminance_integral) * 3.14159265358979323846 * std::max(r2, 1e-12);
    const double p = env_power / (env_power + double(light_power));
    return static_cast<float>(std::clamp(p, 0.1, 0.9));
}

} // namespace kiln::compiler
