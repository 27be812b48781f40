#pragma once
/// \file
/// Render progress on stderr: a bar redrawn in place on a terminal, or one plain line every few
/// seconds, each with an ETA, when stderr is a file or a pipe (the last line, once, at the end).

#include <cstdint>
#include <cstdio>

namespace kiln::app {

class ProgressReporter {
  public:
    /// `enabled` false silences everything (--quiet). `terminal`: redraw in place with '\r'.
    ProgressReporter(bool enabled, bool terminal, uint32_t total_samples, double time_limit_s);

    /// Reports `done` samples per pixel after `elapsed_s` seconds at `rays_per_s`.
    void update(uint32_t done, double elapsed_s, double rays_per_s);
    /// Ends the display (a newline after the bar; a last line when not a terminal).
    void finish(uint32_t done, double elapsed_s, double rays_per_s);

  private:
    /// Seconds left: from the rate so far, capped by the time limit; negative when unknown.
    double eta(uint32_t done, double elapsed_s) const;
    void draw(uint32_t done, double elapsed_s, double rays_per_s);
    void line(uint32_t done, double elapsed_s, double rays_per_s);

    bool enabled_;
    bool terminal_;
    uint32_t total_;
    double time_limit_s_;
    double last_print_s_ = -1.0e30;
};

/// "1.23 M" style scaling of a rate or count.
void format_si(double value, char* out, size_t size);
/// "mm:ss" or "h:mm:ss".
void format_duration(double seconds, char* out, size_t size);

} // namespace kiln::app
