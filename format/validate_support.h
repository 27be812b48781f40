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

/// TriangleTangents, TriangleColors and TriangleUvSet1 (validate_shading.cpp): counts equal to the
/// triangles', finite values, unit or zero tangents with sign +-1; Material::uv_sets only names
/// known slots, and only when TriangleUvSet1 is present.
Status check_triangle_shading(const Checker& c, const SectionViews& views, size_t triangle_count);

} // namespace kiln::format
