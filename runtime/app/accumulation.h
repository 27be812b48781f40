#pragma once
/// \file
/// Combining the accumulation buffers of several renderers (devices of one process, MPI ranks) that
/// each hold some of a render's sample indices, and turning sums into the means the outputs hold.
///
/// Summation-order bound (docs/multi-gpu.md): a pixel's n samples x_i are added in float by every
/// renderer in index order, and the partial sums of the parts are added in double and rounded to
/// float once. A single renderer's sum is within gamma(n-1) * sum|x_i| of the exact sum
/// (gamma(k) = k*u / (1 - k*u), u = 2^-24; "Accuracy and Stability of Numerical Algorithms",
/// N. J. Higham, section 4.2); the combined sum is within gamma(n) * sum|x_i| for any split (each
/// part's own float sum, then the double additions and one rounding), so the two differ by at most
/// 2 * gamma(n) * sum|x_i|; dividing by n adds one rounding of the mean to each.
/// One part holding every sample gives the single renderer's bits exactly.

#include "format/status.h"
#include "runtime/app/backend.h"

#include <cstdint>
#include <vector>

namespace kiln::app {

/// Running double-precision sums of several AccumulationStates of one image.
class StateSum {
  public:
    /// Adds `part`: its radiance and AOV sums (MaterialId, the value of sample 0, by max: parts that
    /// never rendered sample 0 hold -1, the "miss" value) and its counters. The first part fixes
    /// the buffer sizes; later parts must match.
    Status add(const AccumulationState& part);
    /// The total rounded to float; `samples_done` is the caller's.
    void result(uint32_t samples_done, AccumulationState& out) const;
    bool empty() const { return parts_ == 0; }

  private:
    uint32_t parts_ = 0;
    uint64_t samples_ = 0, rays_ = 0, nonfinite_ = 0;
    std::vector<double> radiance_;
    std::vector<double> aovs_[host::kAovCount];
};

/// The mean radiance of `state` (sum / samples_done), computed as the backends do (sum times the
/// float reciprocal), so a state holding every sample gives a single renderer's bits.
void state_mean_radiance(const AccumulationState& state, std::vector<float>& out);
/// The mean of one AOV (MaterialId: sample 0's value, not divided); empty when not accumulated.
void state_mean_aov(const AccumulationState& state, host::Aov aov, std::vector<float>& out);

} // namespace kiln::app
