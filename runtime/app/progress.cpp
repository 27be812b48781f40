#include "runtime/app/progress.h"

#include <algorithm>
#include <cmath>

namespace kiln::app {
namespace {

constexpr double kTerminalInterval = 0.1; ///< seconds between redraws of the bar
constexpr double kLineInterval = 5.0;     ///< seconds between plain lines
constexpr int kBarWidth = 28;

} // namespace

void format_si(double value, char* out, size_t size) {
    const char* units[] = {"", "k", "M", "G", "T"};
    int u = 0;
    while (std::fabs(value) >= 1000.0 && u < 4) {
        value /= 1000.0;
        ++u;
    }
    std::snprintf(out, size, "%.2f %s", value, units[u]);
}

void format_duration(double seconds, char* out, size_t size) {
    if (!std::isfinite(seconds) || seconds < 0.0) {
        std::snprintf(out, size, "--:--");
        return;
    }
    const long s = std::lround(seconds);
    if (s >= 3600) {
        std::snprintf(out, size, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
    } else {
        std::snprintf(out, size, "%02ld:%02ld", s / 60, s % 60);
    }
}

ProgressReporter::ProgressReporter(bool enabled, bool terminal, uint32_t total_samples,
                                   double time_limit_s)
    : enabled_(enabled), terminal_(terminal), total_(total_samples), time_limit_s_(time_limit_s) {}

double ProgressReporter::eta(uint32_t done, double elapsed_s) const {
    double remaining = done ? elapsed_s * (total_ - done) / done : -1.0;
    if (time_limit_s_ > 0.0) remaining = std::min(remaining, std::max(0.0, time_limit_s_ - elapsed_s));
    return remaining;
}

void ProgressReporter::update(uint32_t done, double elapsed_s, double rays_per_s) {
    if (!enabled_) return;
    // The last line is finish()'s, printed once: a plain line at 100 % here would repeat it.
    if (!terminal_ && done >= total_) return;
    const double interval = terminal_ ? kTerminalInterval : kLineInterval;
    if (elapsed_s - last_print_s_ < interval) return;
    last_print_s_ = elapsed_s;
    if (terminal_) {
        draw(done, elapsed_s, rays_per_s);
    } else {
        line(done, elapsed_s, rays_per_s);
    }
}

void ProgressReporter::finish(uint32_t done, double elapsed_s, double rays_per_s) {
    if (!enabled_) return;
    if (terminal_) {
        draw(done, elapsed_s, rays_per_s);
        std::fputc('\n', stderr);
    } else {
        line(done, elapsed_s, rays_per_s);
    }
    std::fflush(stderr);
}

void ProgressReporter::draw(uint32_t done, double elapsed_s, double rays_per_s) {
    const double fraction = total_ ? static_cast<double>(done) / total_ : 1.0;
    const int filled = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * kBarWidth);
    char bar[kBarWidth + 1];
    for (int i = 0; i < kBarWidth; ++i) bar[i] = i < filled ? '#' : '-';
    bar[kBarWidth] = '\0';
    char elapsed[32], remaining[32], rate[32];
    format_duration(elapsed_s, elapsed, sizeof(elapsed));
    format_duration(eta(done, elapsed_s), remaining, sizeof(remaining));
    format_si(rays_per_s, rate, sizeof(rate));
    // \033[K clears what a longer previous line left behind.
    std::fprintf(stderr, "\r[%s] %u/%u spp  %s elapsed  ETA %s  %srays/s\033[K", bar, done, total_,
                 elapsed, remaining, rate);
    std::fflush(stderr);
}

void ProgressReporter::line(uint32_t done, double elapsed_s, double rays_per_s) {
    char elapsed[32], remaining[32], rate[32];
    format_duration(elapsed_s, elapsed, sizeof(elapsed));
    format_duration(eta(done, elapsed_s), remaining, sizeof(remaining));
    format_si(rays_per_s, rate, sizeof(rate));
    const double percent = total_ ? 100.0 * done / total_ : 100.0;
    // Logs and CI keep these lines: each says how long is left, the last one what it took.
    if (done >= total_) {
        std::fprintf(stderr, "progress: %u/%u spp (100%%), %s elapsed, done, %srays/s\n", done, total_,
                     elapsed, rate);
    } else {
        std::fprintf(stderr, "progress: %u/%u spp (%.0f%%), %s elapsed, ETA %s, %srays/s\n", done, total_,
                     percent, elapsed, remaining, rate);
    }
    std::fflush(stderr);
}

} // namespace kiln::app
