#pragma once
/// \file
/// Schema helpers for the course-dialect JSON: case-insensitive key lookup with unknown-key warnings,
/// typed reads whose errors name the file and the JSON pointer (RFC 6901) of the offending value.
/// Internal to compiler/scene_json.cpp.

#include "format/status.h"

#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include <cctype>
#include <cmath>
#include <initializer_list>
#include <string>
#include <vector>

namespace kiln::compiler::json {

/// Document order is kept (materials are numbered as written).
using Json = nlohmann::ordered_json;

/// `pointer` + "/" + token, escaping '~' and '/' as RFC 6901 requires.
inline std::string child_pointer(const std::string& pointer, const std::string& token) {
    std::string out = pointer;
    out += '/';
    for (char c : token) {
        if (c == '~') out += "~0";
        else if (c == '/') out += "~1";
        else out += c;
    }
    return out;
}

inline std::string child_pointer(const std::string& pointer, size_t index) {
    return child_pointer(pointer, std::to_string(index));
}

inline bool iequals(const std::string& a, const char* b) {
    size_t i = 0;
    for (; i < a.size() && b[i]; ++i)
        if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i])))
            return false;
    return i == a.size() && b[i] == 0;
}

/// A short description of a JSON value's type, for "expected X, got Y" messages.
inline std::string type_name(const Json& v) {
    if (v.is_number()) return "a number";
    if (v.is_string()) return "the string \"" + v.get<std::string>() + "\"";
    if (v.is_array()) return "an array of " + std::to_string(v.size());
    if (v.is_object()) return "an object";
    if (v.is_boolean()) return "a boolean";
    return "null";
}

/// Context shared by all reads of one file.
struct Context {
    std::string file;
    std::vector<std::string>* warnings = nullptr;

    Status error(const std::string& pointer, const std::string& message) const {
        return Status::error(file + ": " + (pointer.empty() ? std::string("/") : pointer) + ": " + message);
    }
    void warn(const std::string& pointer, const std::string& message) const {
        if (warnings) warnings->push_back(file + ": " + (pointer.empty() ? std::string("/") : pointer) + ": " + message);
    }
};

/// Walks the keys of one JSON object. Keys are matched case-insensitively against a list of accepted
/// spellings; keys never asked for are reported by warn_unknown().
class ObjectReader {
  public:
    ObjectReader(const Context& ctx, const Json& object, std::string pointer)
        : ctx_(ctx), object_(object), pointer_(std::move(pointer)), used_(object.size(), false) {}

    /// Finds the key matching any of `names`; `value` is null when absent. Two keys that both match
    /// (e.g. "RGB" and "rgb", or "LENS_RADIUS" and "LENSRADIUS") are an error.
    Status find(std::initializer_list<const char*> names, const Json*& value, std::string& pointer) {
        value = nullptr;
        size_t i = 0;
        std::string found;
        for (auto it = object_.begin(); it != object_.end(); ++it, ++i) {
            bool match = false;
            for (const char* n : names) match = match || iequals(it.key(), n);
            if (!match) continue;
            if (value)
                return ctx_.error(pointer_, "keys \"" + found + "\" and \"" + it.key() +
                                                "\" mean the same thing; give only one");
            value = &it.value();
            found = it.key();
            last_key_ = found;
            pointer = child_pointer(pointer_, it.key());
            used_[i] = true;
        }
        return Status::success();
    }

    /// Like find(), but a missing key is an error naming the first spelling.
    Status require(std::initializer_list<const char*> names, const Json*& value, std::string& pointer) {
        KILN_TRY(find(names, value, pointer));
        if (!value) return ctx_.error(pointer_, std::string("missing required key \"") + *names.begin() + "\"");
        return Status::success();
    }

    /// A warning for every key no find() matched.
    void warn_unknown() const {
        size_t i = 0;
        for (auto it = object_.begin(); it != object_.end(); ++it, ++i)
            if (!used_[i]) ctx_.warn(child_pointer(pointer_, it.key()), "unknown key \"" + it.key() + "\" ignored");
    }

    const std::string& pointer() const { return pointer_; }

    /// The key (as written) that the last successful find() matched.
    const std::string& last_key() const { return last_key_; }

    /// True when the object has a key matching `name` that no find() asked for yet.
    bool has_unused(const char* name) const {
        size_t i = 0;
        for (auto it = object_.begin(); it != object_.end(); ++it, ++i)
            if (!used_[i] && iequals(it.key(), name)) return true;
        return false;
    }

  private:
    const Context& ctx_;
    const Json& object_;
    std::string pointer_;
    std::vector<bool> used_;
    std::string last_key_;
};

/// A finite float (integers accepted). Doubles that overflow float are non-finite, hence errors.
inline Status read_float(const Context& ctx, const Json& v, const std::string& pointer, float& out) {
    if (!v.is_number()) return ctx.error(pointer, "expected a number, got " + type_name(v));
    out = static_cast<float>(v.get<double>());
    if (!std::isfinite(out)) return ctx.error(pointer, "non-finite number (does not fit a 32-bit float)");
    return Status::success();
}

/// A positive integer (an integral float such as 800.0 is accepted).
inline Status read_positive_int(const Context& ctx, const Json& v, const std::string& pointer, uint32_t max,
                                uint32_t& out) {
    if (!v.is_number()) return ctx.error(pointer, "expected a positive integer, got " + type_name(v));
    const double d = v.get<double>();
    if (!(d >= 1.0) || d != std::floor(d) || d > static_cast<double>(max))
        return ctx.error(pointer, "expected a positive integer (at most " + std::to_string(max) + "), got " + v.dump());
    out = static_cast<uint32_t>(d);
    return Status::success();
}

/// An array of exactly `n` finite numbers.
inline Status read_floats(const Context& ctx, const Json& v, const std::string& pointer, size_t n, float* out) {
    if (!v.is_array() || v.size() != n)
        return ctx.error(pointer, "expected an array of " + std::to_string(n) + " numbers, got " + type_name(v));
    for (size_t i = 0; i < n; ++i) KILN_TRY(read_float(ctx, v[i], child_pointer(pointer, i), out[i]));
    return Status::success();
}

inline Status read_vec3(const Context& ctx, const Json& v, const std::string& pointer, glm::vec3& out) {
    float f[3];
    KILN_TRY(read_floats(ctx, v, pointer, 3, f));
    out = glm::vec3(f[0], f[1], f[2]);
    return Status::success();
}

inline Status read_bool(const Context& ctx, const Json& v, const std::string& pointer, bool& out) {
    if (!v.is_boolean()) return ctx.error(pointer, "expected true or false, got " + type_name(v));
    out = v.get<bool>();
    return Status::success();
}

inline Status read_string(const Context& ctx, const Json& v, const std::string& pointer, std::string& out) {
    if (!v.is_string()) return ctx.error(pointer, "expected a string, got " + type_name(v));
    out = v.get<std::string>();
    return Status::success();
}

} // namespace kiln::compiler::json
