#pragma once
/// \file
/// The checks behind kiln-render's numeric options, apart from CLI11 so they say in words what a
/// value must be ("--spp must be a positive integer up to 4294967295, got '0'") instead of
/// CLI11's "Value 0 not in range 0.000000 to 1797693...". Each returns an empty string for a good
/// value and the message otherwise; the command line turns a message into exit status 2.
/// (CLI11 runs these checks on the text before converting it, so "-1" never reaches its
/// "Could not convert".)

#include <cstdint>
#include <string>

namespace kiln::app {

/// Largest image edge kiln-render accepts (the compiler's RES limit too).
inline constexpr uint32_t kMaxImageEdge = 65536;

/// `text` is a decimal integer in [min, max]. `note` is added in parentheses (what the number is,
/// or what 0 means: "0 = all cores"). Messages leave out the option name, which CLI11 puts in
/// front ("--spp: must be a positive integer up to 4294967295, got '0'").
std::string check_integer(const std::string& text, uint64_t min, uint64_t max,
                          const char* note = nullptr);

/// `text` is a finite number of seconds, > 0 (`allow_zero` false) or >= 0.
std::string check_seconds(const std::string& text, bool allow_zero);

/// `text` is a relative error: a finite number in (0, 1] (--target-noise).
std::string check_relative_error(const std::string& text);

/// Parses --res "WxH" (each edge 1..kMaxImageEdge). Returns "" and sets w/h, or the message.
std::string parse_resolution(const std::string& text, uint32_t& w, uint32_t& h);

} // namespace kiln::app
