#pragma once
/// \file
/// Adaptive sampling to a noise target (kiln-render --target-noise E --min-spp N, docs/kiln-render.md):
/// the error estimate, the stopping rule and when it runs. Both backends keep the same state (the
/// odd-index samples' radiance sum beside the total, and a stop word per pixel:
/// runtime/core/adaptive.h). The rule runs here, on the host, on sums read back from the CPU
/// backend, and as kernels over its own sums on the CUDA backend (runtime/cuda/adaptive_decisions.h);
/// both use runtime/core/adaptive_rule.h's arithmetic and order of sums, so the CPU and the GPU
/// make the same decisions from the same sums.
///
/// Estimator: the "two half-buffers" idea of Dammertz, Hanika, Keller and Lensch, "A Hierarchical
/// Automatic Stopping Condition for Monte Carlo Global Illumination" (WSCG 2010), which Cycles'
/// adaptive sampling also uses (there as |I - A| against sqrt(I), with a block filter). Samples of even and odd index are independent estimates A and B of the
/// pixel, each of half the samples; with I = (A + B) / 2, E[(A - B)^2] = 4 Var(I), so
/// |A - B| / (A + B) estimates the relative standard error of I. It is pooled as a root mean square
/// over a 3x3 window (9 pairs: the estimate's own spread drops to about 1/sqrt(18) of it), with the
/// mean floored at kDarkFloor so black pixels are judged by absolute noise.
///
/// Goal (--adaptive-goal): with per-sample relative spread r_i in pixel i and n_i samples, the
/// pixel's error is about r_i / sqrt(n_i). "pixel" stops every pixel at error E, so n_i ~ r_i^2;
/// that spends on the hardest pixels and can never beat a uniform render on the image's MEAN
/// error (mean(r^2) >= mean(r)^2). "mean" minimises the mean error for the samples spent: by
/// Lagrange on sum r_i / sqrt(n_i) with sum n_i fixed, n_i ~ r_i^(2/3); with M = mean r^(2/3),
/// n_i = (M / E)^2 r_i^(2/3) reaches an image mean error of E with N M^3 / E^2 samples, never more
/// than uniform's N mean(r)^2 / E^2 (power means). Pixel i stops once
/// err_i <= E r_i^(2/3) / M, M re-estimated over the whole image at each decision point
/// ("mean-samples": that rule, equal cost per sample).
///
/// Cost ("mean", the default): a pixel's samples do not cost the same (a path through glass traces
/// more rays than one that sees the lamp), and time, not samples, is what a render spends. With
/// c_i the pixel's cost per sample, minimising sum r_i / sqrt(n_i) subject to sum c_i n_i = T
/// gives, by Lagrange (-r_i n_i^(-3/2) / 2 + lambda c_i = 0), n_i = K (r_i / c_i)^(2/3). The image's
/// mean error is then K^(-1/2) mean(r_i^(2/3) c_i^(1/3)); with M' = mean(r^(2/3) c^(1/3)), setting
/// it to E gives K = (M' / E)^2, so pixel i's own error at its count is
/// r_i / sqrt(n_i) = E r_i^(2/3) c_i^(1/3) / M', and it stops once err_i <= E r_i^(2/3) c_i^(1/3) / M'
/// (c = 1 everywhere is the rule above; a common factor of c cancels, only relative cost counts).
/// Time spent: sum c_i n_i = N M'^3 / E^2, never more than the equal-cost rule's
/// N mean(c r^(2/3)) M^2 / E^2 for the same mean error E. c_i is the pixel's mean cost per sample
/// in cost units (the film's exact integer cost sum over its count, at least 1): each closest-hit
/// ray that finds a surface counts kHitCostUnits (runtime/core/path.h) and the one that escapes 1,
/// as a hit with its shading, light sample and shadow ray costs several escapes (5-6 on the CPU in
/// sky_object). It is the same on every backend and every run, so decisions stay deterministic.
/// (Version 4 checkpoints and before counted every ray as 1: sky_object's mean-goal renders cost
/// 1.4-1.9x fewer rays than uniform ones of equal error but only 0.89-1.19x less CPU time.)
///
/// Determinism: the rule runs only at fixed sample counts (decision points: --min-spp, then each
/// point plus max(8, point / 8)), from the accumulated sums alone, never from timing; a pixel keeps
/// every sample index it takes, so a pixel still sampling holds what a uniform render holds.

#include "format/status.h"
#include "runtime/app/backend.h"
#include "runtime/core/adaptive_rule.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::app {

/// What the stopping rule aims at (--adaptive-goal; the file comment says why each allocates so).
enum class AdaptiveGoal : uint8_t {
    Mean,        ///< the image's mean relative error at most E for the least cost: n_i ~ (r_i / c_i)^(2/3)
    MeanSamples, ///< the same for the fewest samples (every sample costs the same): n_i ~ r_i^(2/3)
    Pixel,       ///< every pixel's own relative error at most E: n_i ~ r_i^2
};

/// The goal without --adaptive-goal (bench/results/adaptive/2026-12-21-cpu.md: the mean goal
/// wins on the image's mean error, the pixel goal loses to uniform sampling there).
inline constexpr AdaptiveGoal kDefaultAdaptiveGoal = AdaptiveGoal::Mean;

/// "mean", "mean-samples" or "pixel".
const char* adaptive_goal_name(AdaptiveGoal goal);

/// Parses "mean" / "mean-samples" / "pixel"; false for anything else.
bool adaptive_goal_from_name(const std::string& name, AdaptiveGoal& goal);

// The floors (kDarkFloor for the pixel goal, kMeanGoalFloor for the mean goals) are in
// runtime/core/adaptive_rule.h, with the rest of the rule's arithmetic the CUDA backend shares.
// Why the mean goals' floor is 0.01 and not kDarkFloor: with kDarkFloor, the darkest pixels' large
// relative spread drew samples issue 18's metric (|I - R| / (R + 0.01)) does not reward (the ideal
// r^(2/3) allocation's gain over uniform in that metric, from two 1024-spp renders' spreads at
// 64x64: 1.05-1.07x instead of 1.15-1.17x on the cornell, rough_glass and DoFtest bench scenes;
// 1.78x either way on glossy_env).

/// Host words per pixel adaptive sampling adds (counted by kiln-render's memory check): the CPU
/// film's odd sums (3), stop word (1) and cost sum (1), and the rule's copies of the sums (3), odd
/// sums (3), error (1), stop words (1), cost sums (1) and cost (1).
inline constexpr uint32_t kAdaptiveHostFloats = 15;

/// The default --min-spp: max(16, spp / 16), at most spp. Sixteen samples give each half eight,
/// enough for the windowed estimate; spp / 16 bounds what a pixel that happens to see no light
/// (a rare caustic) can lose: it gets at least a uniform render's spp / 16.
uint32_t default_min_spp(uint32_t spp);

/// The first decision point after `samples_done` among the points of the schedule's lattice
/// (min_spp, then p + max(8, p / 8)) whose index is a multiple of `stride` (decision_stride).
uint32_t next_decision_point(uint32_t min_spp, uint32_t samples_done, uint32_t stride = 1);

/// True when `samples_done` is a decision point (see next_decision_point).
bool is_decision_point(uint32_t min_spp, uint32_t samples_done, uint32_t stride = 1);

/// Which lattice points decide while `sampling` of `pixels` pixels still sample: every one down to
/// pixels / 16, then every 2nd, below pixels / 64 every 4th, below pixels / 256 every 8th. A
/// decision reads every pixel's sums, and on a GPU each pass launches and synchronises, whatever
/// the pixels left: when few pixels remain, that fixed cost outweighed their samples (glossy_env
/// on an H200, bench/results/adaptive/2026-12-21-cuda-summary.md), while the samples a thinned
/// schedule adds go to those few pixels only. The count changes only at a decision, so the
/// schedule follows from the stop words (a resumed checkpoint's included) and is the same on every
/// backend.
uint32_t decision_stride(uint64_t sampling, uint64_t pixels);

/// The windowed relative error of every pixel (width x height), from the radiance sums, the
/// odd-index sums and the stop words (empty: no pixel stopped) after `samples_done` samples of the
/// pixels still sampling. A pixel with fewer than 2 samples reads +infinity.
void relative_error_map(uint32_t width, uint32_t height, const std::vector<float>& sum,
                        const std::vector<float>& odd_sum, const std::vector<uint32_t>& stopped_at,
                        uint32_t samples_done, std::vector<float>& error);

/// The windowed per-sample relative spread r of every pixel: the 3x3 root mean square of
/// (A - B)^2 n (n the pixel's own count: (A - B)^2 estimates 4 sigma^2 / n) against the window's
/// mean floored at kMeanGoalFloor; equals relative_error_map * sqrt(n) where the window's counts
/// are equal and its mean is above both floors. A stopped
/// pixel's value comes from its frozen sums and its neighbours', so it needs no state of its own
/// (a checkpoint's sums and stop words give it back). Fewer than 2 samples: +infinity.
void relative_spread_map(uint32_t width, uint32_t height, const std::vector<float>& sum,
                         const std::vector<float>& odd_sum, const std::vector<uint32_t>& stopped_at,
                         uint32_t samples_done, std::vector<float>& spread);

/// The "pixel" rule at a decision point: every pixel still sampling whose error
/// (relative_error_map) is at most `target` stops at `samples_done`. Returns how many stopped now.
uint64_t stop_converged_pixels(const std::vector<float>& error, float target, uint32_t samples_done,
                               std::vector<uint32_t>& stopped_at);

/// Each pixel's cost per sample: its cost sum over its own sample count, at least 1 (a pixel
/// without samples, or a path without rays, still costs its camera sample).
void cost_map(const std::vector<uint32_t>& cost_sum, const std::vector<uint32_t>& stopped_at,
              uint32_t samples_done, std::vector<float>& cost);

/// M' = mean over the pixels with a finite spread of spread^(2/3) cost^(1/3) (`cost` empty: 1
/// everywhere, M = mean spread^(2/3)); 0 when there are none.
double mean_spread_power(const std::vector<float>& spread, const std::vector<float>& cost = {});

/// The "mean" rules at a decision point: every pixel still sampling whose spread r
/// (relative_spread_map) and cost c (cost_map; empty: 1 everywhere, the mean-samples rule) have
/// r / sqrt(samples_done) <= target r^(2/3) c^(1/3) / M' stops at `samples_done` (M':
/// mean_spread_power over every pixel, stopped ones included). Non-finite r keeps sampling.
/// Returns how many stopped now.
uint64_t stop_for_mean_error(const std::vector<float>& spread, float target, uint32_t samples_done,
                             std::vector<uint32_t>& stopped_at, const std::vector<float>& cost = {});

/// The checkpoint settings line of an adaptive render, exact digits: "target 0.01 min-spp 16" for
/// the pixel goal (the text of checkpoints made before --adaptive-goal, which used that rule),
/// "target 0.01 min-spp 16 goal mean" for mean-samples (the mean goal's rule before cost) and
/// "target 0.01 min-spp 16 goal mean-cost" for the mean goal.
std::string adaptive_settings_text(double target, uint32_t min_spp, AdaptiveGoal goal);

/// The adaptive state kiln-render's render loop drives.
class AdaptiveSampler {
  public:
    /// `target` <= 0: not adaptive (every call below is a no-op).
    AdaptiveSampler(double target, uint32_t min_spp, uint32_t width, uint32_t height,
                    AdaptiveGoal goal);

    bool enabled() const { return target_ > 0.0f; }
    uint32_t min_spp() const { return min_spp_; }
    AdaptiveGoal goal() const { return goal_; }
    /// `end` clipped to the next decision point after `samples_done` (decision_stride of the
    /// pixels still sampling).
    uint32_t clip_pass(uint32_t samples_done, uint32_t end) const;
    /// Runs the stopping rule when `samples_done` is a decision point: on the backend where it
    /// can (RenderBackend::decide_stops), else here, giving the backend the new stop words.
    Status after_pass(RenderBackend& backend, uint32_t samples_done);
    /// Continues from a checkpoint's stop words (their size is checked by the backend).
    void restore(const std::vector<uint32_t>& stopped_at);
    /// True once every pixel has stopped (the render is done before --spp).
    bool all_stopped() const;
    /// Reads the backend's stop words back when its own decisions changed them (a device
    /// download); stopped_at() is current after it.
    Status sync_stop_words(const RenderBackend& backend);
    /// The stop words (empty when not adaptive), as of the last sync_stop_words when the backend
    /// decides.
    const std::vector<uint32_t>& stopped_at() const { return stopped_at_; }
    /// The decisions so far and their seconds (--stats).
    const DecisionTimes& decision_times() const { return times_; }

  private:
    StopRule rule() const;
    uint32_t stride() const;

    float target_;
    uint32_t min_spp_;
    uint32_t width_, height_;
    AdaptiveGoal goal_;
    std::vector<uint32_t> stopped_at_;
    uint64_t stopped_count_ = 0; ///< pixels stopped so far
    bool words_stale_ = false;   ///< the backend decided since stopped_at_ was read
    std::vector<float> sum_, odd_, error_; ///< scratch, kept between decisions (error_: the
                                           ///< spread map under the mean goals)
    std::vector<uint32_t> cost_sums_;      ///< scratch: the backend's cost sums (mean goal)
    std::vector<float> cost_;              ///< scratch: cost_map of cost_sums_
    DecisionTimes times_;
};

/// The distribution over `pixels` pixels of stop words `stopped_at` (empty: none stopped).
SppDistribution spp_distribution(const std::vector<uint32_t>& stopped_at, uint64_t pixels,
                                 uint32_t samples_done, uint32_t spp_requested);

} // namespace kiln::app
