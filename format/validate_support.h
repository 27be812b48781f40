#pragma once
/// \file
/// Helpers shared by the validation files (validate.cpp and the per-feature validate_*.cpp): the
/// checking context and typed views of section bytes. Internal to format/.

#include "format/kiln_format.h"
#include "format/status.h"
#include "format/validate.h"

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kiln::format {

/// True when all `n` floats at `v` are finite.
inline bool finite_all(const float* v, size_t n) {
    for (size_t i = 0; i < n; ++i) {
        if (!std::isfinite(v[i])) return false;
    }
    return true;
}

/// The elements of a section's bytes (empty when the section is absent). Strides were checked by
/// validate_layout, so the byte count is a multiple of sizeof(T).
template <class T> std::span<const T> typed(const std::span<const uint8_t>* bytes) {
    if (bytes == nullptr) return {};
    return {reinterpret_cast<const T*>(bytes->data()), bytes->size() / sizeof(T)};
}

/// Validation context: the file name for messages plus the string table.
struct Checker {
    const std::string& name;
    std::span<const uint8_t> strings;

    Status fail(const std::string& where, const std::string& what) const {
        return Status::error(name + ": " + where + ": " + what);
    }
    bool string_ok(uint32_t id) const {
        if (id == kNone) return true;
        return id < strings.size() && (id == 0 || strings[id - 1] == 0);
    }
};

/// Every triangle and analytic primitive covered by a leaf of the tree in `section` (the flags a
/// tree walk set), else an error naming the first one left out.
inline Status check_all_covered(const Checker& c, const char* section, const std::vector<uint8_t>& triangles,
                                const std::vector<uint8_t>& analytics) {
    for (size_t p = 0; p < triangles.size(); ++p) {
        if (triangles[p] == 0) return c.fail(section, "triangle " + std::to_string(p) + " in no leaf");
    }
    for (size_t p = 0; p < analytics.size(); ++p) {
        if (analytics[p] == 0) return c.fail(section, "analytic primitive " + std::to_string(p) + " in no leaf");
    }
    return Status::success();
}

/// TriangleTangents, TriangleColors and TriangleUvSet1 (validate_shading.cpp): counts equal to the
/// triangles', finite values, unit or zero tangents with sign +-1; Material::uv_sets only names
/// known slots, and only when TriangleUvSet1 is present.
Status check_triangle_shading(const Checker& c, const SectionViews& views, size_t triangle_count);

} // namespace kiln::format
