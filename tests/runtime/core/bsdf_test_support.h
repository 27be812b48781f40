#pragma once
/// \file
/// Checks shared by the BSDF tests: the random triple a sample consumes, and the chi-square test
/// that directions drawn by bsdf_sample follow bsdf_pdf over the whole sphere.

#include "runtime/core/bsdf.h"
#include "tests/runtime/core/stat_test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace kiln::test {

inline BsdfRandom random_triple(uint32_t seed, uint32_t i) {
    return {test_uniform(seed, i, 0), test_uniform(seed, i, 1), test_uniform(seed, i, 2)};
}

/// Draws n directions for wo from stream `seed` into a 48 x 64 histogram over the sphere and
/// compares them with the counts bsdf_pdf predicts (quadrature x quadrature points per cell):
/// the fraction of valid samples must match the pdf's mass (binomial, 5 sigma, plus
/// `mass_slack` for the quadrature error) and Pearson's chi-square must not reject at
/// `significance`. `what` names the case in failures.
inline void expect_samples_follow_pdf(const format::Material& m, Vec3 wo, int n, uint32_t seed, int quadrature,
                                      double mass_slack, double significance, const std::string& what) {
    DirectionHistogram h(48, 64, -1.0);
    int valid = 0;
    for (int i = 0; i < n; ++i) {
        const BsdfSample s = bsdf_sample(m, wo, random_triple(seed, static_cast<uint32_t>(i)));
        if (!s.valid) continue;
        h.add(s.wi);
        ++valid;
    }
    const auto e = h.expected([&](Vec3 wi) { return double(bsdf_pdf(m, wo, wi)); }, n, quadrature);
    double mass = 0.0;
    for (double v : e) mass += v / n;
    const double p_valid = double(valid) / n;
    EXPECT_NEAR(p_valid, mass, 5.0 * std::sqrt(mass * (1.0 - mass) / n) + mass_slack) << what;
    const auto r = chi_square(h.counts(), e);
    EXPECT_GT(r.p_value, significance) << what << " statistic " << r.statistic << " dof " << r.dof;
}

} // namespace kiln::test
