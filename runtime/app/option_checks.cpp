#include "runtime/app/option_checks.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace kiln::app {
namespace {

/// Parses a whole string of decimal digits (no sign, no spaces) into `out`; false on overflow.
bool parse_digits(const std::string& text, uint64_t& out) {
    if (text.empty() || text.size() > 20)
        return false;
    uint64_t v = 0;
    for (const char c : text) {
        if (c < '0' || c > '9')
            return false;
        const uint64_t digit = static_cast<uint64_t>(c - '0');
        if (v > (UINT64_MAX - digit) / 10)
            return false;
        v = v * 10 + digit;
    }
    out = v;
    return true;
}

std::string range_words(uint64_t min, uint64_t max) {
    if (min == 0)
        return "a non-negative integer up to " + std::to_string(max);
    if (min == 1)
        return "a positive integer up to " + std::to_string(max);
    return "an integer from " + std::to_string(min) + " to " + std::to_string(max);
}

} // namespace

std::string check_integer(const std::string& text, uint64_t min, uint64_t max, const char* note) {
    uint64_t v = 0;
    if (parse_digits(text, v) && v >= min && v <= max)
        return {};
    const std::string why = note != nullptr ? std::string(" (") + note + ")" : std::string();
    return "must be " + range_words(min, max) + why + ", got '" + text + "'";
}

std::string check_seconds(const std::string& text, bool allow_zero) {
    const char* begin = text.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    const bool number =
        !text.empty() && end == begin + text.size() && errno == 0 && std::isfinite(v);
    if (number && (allow_zero ? v >= 0.0 : v > 0.0))
        return {};
    return std::string("must be ") + (allow_zero ? "zero or a positive" : "a positive") +
           " number of seconds (fractions allowed), got '" + text + "'";
}

std::string check_relative_error(const std::string& text) {
    const char* begin = text.c_str();
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(begin, &end);
    if (!text.empty() && end == begin + text.size() && errno == 0 && v > 0.0 && v <= 1.0) return {};
    return "must be a relative error above 0 and at most 1 (0.01 = 1 % noise), got '" + text + "'";
}

std::string parse_resolution(const std::string& text, uint32_t& w, uint32_t& h) {
    const size_t x = text.find_first_of("xX");
    uint64_t a = 0, b = 0;
    if (x == std::string::npos || !parse_digits(text.substr(0, x), a) ||
        !parse_digits(text.substr(x + 1), b) || a == 0 || b == 0) {
        return "must be WIDTHxHEIGHT in pixels, two positive integers (e.g. 800x600), got '" +
               text + "'";
    }
    if (a > kMaxImageEdge || b > kMaxImageEdge) {
        return "each side must be at most " + std::to_string(kMaxImageEdge) + " pixels, got '" +
               text + "'";
    }
    w = static_cast<uint32_t>(a);
    h = static_cast<uint32_t>(b);
    return {};
}

} // namespace kiln::app
