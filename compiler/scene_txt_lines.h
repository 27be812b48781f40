#pragma once
/// \file
/// Lines, tokens and located messages of the legacy `.txt` scene reader. Internal to
/// compiler/scene_txt*.cpp.

#include "format/status.h"

#include <glm/glm.hpp>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler::txt {

/// One line of the file, split on whitespace, with any `//` comment removed.
struct Line {
    size_t number = 0;               ///< 1-based
    std::vector<std::string> tokens; ///< empty for a blank line and for a whole-line comment
    bool comment = false;            ///< the line held only a comment

    bool blank() const { return tokens.empty() && !comment; }
    /// The first token in upper case ("" for a blank or comment line).
    std::string key() const;
};

/// Splits `text` into lines (LF or CRLF; a UTF-8 byte order mark is skipped). A token starting
/// with `//` ends the line's tokens; `#` at the start of a line is a comment too (students used it).
std::vector<Line> split_lines(const std::string& text);

/// `s` in upper case (ASCII).
std::string upper(const std::string& s);

/// True for MATERIAL, CAMERA and OBJECT (any case): the lines that open a block.
bool opens_block(const Line& line);

/// The file being read: located errors and warnings, and the lenient switch.
class Source {
  public:
    Source(std::string file, bool lenient, std::vector<std::string>& warnings)
        : file_(std::move(file)), lenient_(lenient), warnings_(warnings) {}

    /// "file:line: TOKEN".
    std::string where(const Line& line, const std::string& token) const;
    /// "file:line: TOKEN: message".
    Status error(const Line& line, const std::string& token, const std::string& message) const;
    void warn(const Line& line, const std::string& token, const std::string& message) const;
    /// An error, or with --lenient a warning (then success: the caller skips the line).
    Status unknown(const Line& line, const std::string& token, const std::string& message) const;

    /// The numbers after the key: exactly `count` of them (more are ignored with a warning, as
    /// the course loader ignored them). Each must be a finite float.
    Status numbers(const Line& line, size_t count, double* out) const;
    Status number(const Line& line, double& out) const { return numbers(line, 1, &out); }
    Status vec3(const Line& line, glm::dvec3& out) const;
    /// The token `index` (1 = the first after the key) as a positive integer of at most `max`.
    Status positive_int(const Line& line, size_t index, double max, uint64_t& out) const;
    /// An error unless `value` (a word or path that goes into the JSON) is valid UTF-8.
    Status text(const Line& line, const std::string& token, const std::string& value) const;
    /// The rest of the line after the key, as one string (a path); an error when it is missing or
    /// not valid UTF-8.
    Status rest(const Line& line, std::string& out) const;

    const std::string& file() const { return file_; }
    bool lenient() const { return lenient_; }

  private:
    std::string file_;
    bool lenient_;
    std::vector<std::string>& warnings_;
};

/// True when `s` is well-formed UTF-8 (JSON strings must be).
bool valid_utf8(const std::string& s);

/// Parses one number token. Unlike the course's atof, which read "abc" as 0, the whole token must
/// be a number (".98", "5", "-1e-3", "+2"), finite as a float.
bool parse_number(const std::string& token, double& out);

} // namespace kiln::compiler::txt
