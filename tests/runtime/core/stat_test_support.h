#pragma once
/// \file
/// Statistics for the sampling tests: a histogram over directions with the expected counts from a
/// numerically integrated density, Pearson's chi-square test with low-count cells pooled, and a
/// running mean with its standard error. Test-only code (double precision is fine here).

#include "runtime/core/math.h"
#include "runtime/core/rng.h"

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

namespace kiln::test {

inline constexpr double kPiDouble = 3.14159265358979323846;

/// Deterministic uniform numbers for tests: sample i, dimension d of stream `seed`.
inline float test_uniform(uint32_t seed, uint32_t i, uint32_t d) {
    return rng_uniform(RngKey{seed, 0x7e57u, i}, d);
}

/// Regularised upper incomplete gamma Q(a, x) = Gamma(a, x) / Gamma(a): the series for x < a + 1,
/// Lentz's continued fraction otherwise (Press et al., "Numerical Recipes", sec. 6.2).
inline double gamma_q(double a, double x) {
    if (x <= 0.0) return 1.0;
    const double log_prefix = -x + a * std::log(x) - std::lgamma(a);
    if (x < a + 1.0) {
        double term = 1.0 / a;
        double sum = term;
        for (int n = 1; n < 100000; ++n) {
            term *= x / (a + n);
            sum += term;
            if (std::fabs(term) < std::fabs(sum) * 1e-15) break;
        }
        return 1.0 - sum * std::exp(log_prefix);
    }
    const double tiny = 1e-300;
    double b = x + 1.0 - a;
    double c = 1.0 / tiny;
    double d = 1.0 / b;
    double h = d;
    for (int i = 1; i < 100000; ++i) {
        const double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (std::fabs(d) < tiny) d = tiny;
        c = b + an / c;
        if (std::fabs(c) < tiny) c = tiny;
        d = 1.0 / d;
        const double delta = d * c;
        h *= delta;
        if (std::fabs(delta - 1.0) < 1e-15) break;
    }
    return std::exp(log_prefix) * h;
}

struct ChiSquareResult {
    double statistic = 0.0;
    int dof = 0;
    double p_value = 0.0;
    int pooled_cells = 0;
};

/// Pearson's chi-square of observed against expected counts. Cells whose expected count is below
/// `min_expected` are pooled into one cell (as in Mitsuba's chi2 tests), so the asymptotic
/// distribution holds. p_value is the probability of a statistic at least this large under H0.
inline ChiSquareResult chi_square(const std::vector<double>& observed,
                                  const std::vector<double>& expected, double min_expected = 5.0) {
    ChiSquareResult r;
    double pool_obs = 0.0, pool_exp = 0.0;
    int cells = 0;
    for (size_t i = 0; i < observed.size(); ++i) {
        if (expected[i] < min_expected) {
            pool_obs += observed[i];
            pool_exp += expected[i];
            ++r.pooled_cells;
            continue;
        }
        r.statistic += (observed[i] - expected[i]) * (observed[i] - expected[i]) / expected[i];
        ++cells;
    }
    if (pool_exp > 0.0 || pool_obs > 0.0) {
        if (pool_exp <= 0.0) {
            r.statistic = std::numeric_limits<double>::infinity();
        } else {
            r.statistic += (pool_obs - pool_exp) * (pool_obs - pool_exp) / pool_exp;
        }
        ++cells;
    }
    r.dof = cells - 1;
    r.p_value = r.dof > 0 ? gamma_q(0.5 * r.dof, 0.5 * r.statistic) : 1.0;
    return r;
}

/// A histogram over directions in cells of equal solid angle: `cos_bins` slices of cos(theta) over
/// [cos_min, 1] times `phi_bins` slices of phi.
class DirectionHistogram {
  public:
    DirectionHistogram(int cos_bins, int phi_bins, double cos_min)
        : cos_bins_(cos_bins), phi_bins_(phi_bins), cos_min_(cos_min),
          counts_(static_cast<size_t>(cos_bins * phi_bins), 0.0) {}

    void add(Vec3 w) {
        const double x = w.x, y = w.y, z = w.z;
        const double c = z / std::sqrt(x * x + y * y + z * z);
        double phi = std::atan2(y, x);
        if (phi < 0.0) phi += 2.0 * kPiDouble;
        int ic = static_cast<int>((c - cos_min_) / (1.0 - cos_min_) * cos_bins_);
        int ip = static_cast<int>(phi / (2.0 * kPiDouble) * phi_bins_);
        if (ic < 0 || c < cos_min_) return; // outside the domain: counted by nobody (tests check)
        ic = std::min(ic, cos_bins_ - 1);
        ip = std::min(std::max(ip, 0), phi_bins_ - 1);
        counts_[static_cast<size_t>(ic * phi_bins_ + ip)] += 1.0;
    }

    const std::vector<double>& counts() const { return counts_; }

    /// n * integral of pdf over each cell (midpoint rule on sub x sub points, d omega = dcos dphi).
    std::vector<double> expected(const std::function<double(Vec3)>& pdf, double n, int sub) const {
        std::vector<double> e(counts_.size(), 0.0);
        const double dc = (1.0 - cos_min_) / cos_bins_;
        const double dp = 2.0 * kPiDouble / phi_bins_;
        for (int ic = 0; ic < cos_bins_; ++ic) {
            for (int ip = 0; ip < phi_bins_; ++ip) {
                double sum = 0.0;
                for (int a = 0; a < sub; ++a) {
                    const double c = cos_min_ + dc * (ic + (a + 0.5) / sub);
                    const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
                    for (int b = 0; b < sub; ++b) {
                        const double phi = dp * (ip + (b + 0.5) / sub);
                        const Vec3 w{float(s * std::cos(phi)), float(s * std::sin(phi)), float(c)};
                        sum += pdf(w);
                    }
                }
                e[static_cast<size_t>(ic * phi_bins_ + ip)] = n * sum * dc * dp / (sub * sub);
            }
        }
        return e;
    }

  private:
    int cos_bins_, phi_bins_;
    double cos_min_;
    std::vector<double> counts_;
};

/// Running mean and standard error (Welford).
class MeanEstimator {
  public:
    void add(double v) {
        ++n_;
        const double d = v - mean_;
        mean_ += d / n_;
        m2_ += d * (v - mean_);
    }
    double mean() const { return mean_; }
    double variance() const { return n_ > 1 ? m2_ / (n_ - 1) : 0.0; }
    double standard_error() const { return n_ > 0 ? std::sqrt(variance() / n_) : 0.0; }
    uint64_t count() const { return n_; }

  private:
    uint64_t n_ = 0;
    double mean_ = 0.0;
    double m2_ = 0.0;
};

/// A unit direction at polar angle theta (radians) in the xz-plane tilted by phi.
inline Vec3 direction_at(double theta, double phi = 0.3) {
    return {float(std::sin(theta) * std::cos(phi)), float(std::sin(theta) * std::sin(phi)),
            float(std::cos(theta))};
}

} // namespace kiln::test
