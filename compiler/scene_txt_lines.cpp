/// \file
/// Lines, tokens and located messages of the legacy `.txt` scene reader.

#include "compiler/scene_txt_lines.h"

#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>

namespace kiln::compiler::txt {

std::string upper(const std::string& s) {
    std::string out = s;
    for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return out;
}

std::string Line::key() const { return tokens.empty() ? std::string() : upper(tokens[0]); }

namespace {

Line split_line(const std::string& text, size_t number) {
    Line line;
    line.number = number;
    size_t i = 0;
    while (i < text.size()) {
        while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
        if (i == text.size()) break;
        size_t end = i;
        while (end < text.size() && !std::isspace(static_cast<unsigned char>(text[end]))) ++end;
        std::string token = text.substr(i, end - i);
        const size_t slashes = token.find("//");
        if (slashes != std::string::npos) { // `RGB 1 1 1 //white` and `MATERIAL 0 //light`
            if (slashes > 0) line.tokens.push_back(token.substr(0, slashes));
            break;
        }
        if (line.tokens.empty() && token[0] == '#') break;
        line.tokens.push_back(std::move(token));
        i = end;
    }
    if (line.tokens.empty()) {
        for (char c : text)
            if (!std::isspace(static_cast<unsigned char>(c))) line.comment = true;
    }
    return line;
}

} // namespace

std::vector<Line> split_lines(const std::string& text) {
    std::vector<Line> lines;
    size_t start = text.compare(0, 3, "\xEF\xBB\xBF") == 0 ? 3 : 0;
    size_t number = 1;
    while (start <= text.size()) {
        size_t end = text.find('\n', start);
        if (end == std::string::npos) end = text.size();
        lines.push_back(split_line(text.substr(start, end - start), number++));
        start = end + 1;
    }
    return lines;
}

bool opens_block(const Line& line) {
    const std::string k = line.key();
    return k == "MATERIAL" || k == "CAMERA" || k == "OBJECT";
}

bool parse_number(const std::string& token, double& out) {
    const char* first = token.data();
    const char* last = token.data() + token.size();
    if (first != last && *first == '+') ++first;
    if (first == last) return false;
    const auto [ptr, ec] = std::from_chars(first, last, out);
    if (ec != std::errc() || ptr != last) return false;
    return std::isfinite(out) && std::fabs(out) <= static_cast<double>(std::numeric_limits<float>::max());
}

std::string Source::where(const Line& line, const std::string& token) const {
    return file_ + ":" + std::to_string(line.number) + ": " + token;
}

Status Source::error(const Line& line, const std::string& token, const std::string& message) const {
    return Status::error(where(line, token) + ": " + message);
}

void Source::warn(const Line& line, const std::string& token, const std::string& message) const {
    warnings_.push_back(where(line, token) + ": " + message);
}

Status Source::unknown(const Line& line, const std::string& token, const std::string& message) const {
    if (!lenient_) return error(line, token, message + " (--lenient makes this a warning)");
    warn(line, token, message + "; line ignored (--lenient)");
    return Status::success();
}

Status Source::numbers(const Line& line, size_t count, double* out) const {
    const std::string& key = line.tokens[0];
    const size_t given = line.tokens.size() - 1;
    if (given < count)
        return error(line, key, "expected " + std::to_string(count) + (count == 1 ? " number" : " numbers") +
                                    ", got " + std::to_string(given));
    for (size_t i = 0; i < count; ++i) {
        const std::string& t = line.tokens[i + 1];
        if (!parse_number(t, out[i]))
            return error(line, key, "'" + t + "' is not a number (or does not fit a 32-bit float)");
    }
    if (given > count) warn(line, key, "extra values after the first " + std::to_string(count) + " ignored");
    return Status::success();
}

Status Source::vec3(const Line& line, glm::dvec3& out) const {
    double v[3];
    KILN_TRY(numbers(line, 3, v));
    out = glm::dvec3(v[0], v[1], v[2]);
    return Status::success();
}

Status Source::positive_int(const Line& line, size_t index, double max, uint64_t& out) const {
    const std::string& key = line.tokens[0];
    if (line.tokens.size() <= index) return error(line, key, "expected " + std::to_string(index) + " values");
    double v = 0.0;
    const std::string& t = line.tokens[index];
    if (!parse_number(t, v) || !(v >= 1.0) || v != std::floor(v) || v > max)
        return error(line, key,
                     "expected a positive integer (at most " + std::to_string(static_cast<uint64_t>(max)) + "), got " + t);
    out = static_cast<uint64_t>(v);
    return Status::success();
}

bool valid_utf8(const std::string& s) {
    for (size_t i = 0; i < s.size();) {
        const auto c = static_cast<unsigned char>(s[i]);
        const size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
        if (n == 0 || i + n > s.size()) return false;
        for (size_t k = 1; k < n; ++k)
            if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return false;
        i += n;
    }
    return true;
}

Status Source::text(const Line& line, const std::string& token, const std::string& value) const {
    if (!valid_utf8(value)) return error(line, token, "not valid UTF-8 (file names and words must be)");
    return Status::success();
}

Status Source::rest(const Line& line, std::string& out) const {
    if (line.tokens.size() < 2) return error(line, line.tokens[0], "expected a file name after it");
    out = line.tokens[1];
    for (size_t i = 2; i < line.tokens.size(); ++i) out += " " + line.tokens[i];
    return text(line, line.tokens[0], out);
}

} // namespace kiln::compiler::txt
