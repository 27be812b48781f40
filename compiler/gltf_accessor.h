#pragma once
/// \file
/// Bounds-checked reading of glTF accessors into flat arrays: every component type, normalized
/// integers (glTF 2.0 section 3.11 "Animations"/"Meshes" decoding rules), byte strides, missing
/// bufferViews (zeros) and sparse substitution. Internal to compiler/mesh_gltf.cpp.

#include "format/status.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>
#include <vector>

namespace kiln::compiler::gltf {

inline int component_size(int component_type) {
    switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
    }
}

/// One component at p, converted to float (normalized integers mapped to [-1, 1] / [0, 1]).
template <class T>
inline float component_to_float(const unsigned char* p, bool normalized) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    if constexpr (std::is_same_v<T, float>) {
        return v;
    } else {
        if (!normalized) return static_cast<float>(v);
        constexpr float kMax = static_cast<float>(std::numeric_limits<T>::max());
        return std::max(static_cast<float>(v) / kMax, -1.0f);
    }
}

/// One component at p as an unsigned index.
template <class T>
inline uint32_t component_to_index(const unsigned char* p, bool) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    return static_cast<uint32_t>(v);
}

/// Copies `count` elements of `comps` components of type T from strided memory.
template <class T, class Out>
inline void copy_elements(const unsigned char* base, size_t stride, size_t count, int comps, bool normalized,
                          Out* dst) {
    for (size_t i = 0; i < count; ++i) {
        const unsigned char* e = base + i * stride;
        for (int c = 0; c < comps; ++c) {
            if constexpr (std::is_same_v<Out, float>)
                dst[i * comps + c] = component_to_float<T>(e + c * sizeof(T), normalized);
            else
                dst[i * comps + c] = component_to_index<T>(e + c * sizeof(T), normalized);
        }
    }
}

template <class Out>
inline bool copy_any(int component_type, const unsigned char* base, size_t stride, size_t count, int comps,
                     bool normalized, Out* dst) {
    switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: copy_elements<int8_t>(base, stride, count, comps, normalized, dst); return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: copy_elements<uint8_t>(base, stride, count, comps, normalized, dst); return true;
    case TINYGLTF_COMPONENT_TYPE_SHORT: copy_elements<int16_t>(base, stride, count, comps, normalized, dst); return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: copy_elements<uint16_t>(base, stride, count, comps, normalized, dst); return true;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: copy_elements<uint32_t>(base, stride, count, comps, normalized, dst); return true;
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
        if constexpr (std::is_same_v<Out, float>) {
            copy_elements<float>(base, stride, count, comps, normalized, dst);
            return true;
        }
        return false;
    default: return false;
    }
}

/// Pointer to `count` elements of `elem_size` bytes at `offset` in bufferView `view`, spaced by
/// `stride`, or nullptr with `err` set when any byte would fall outside the view or its buffer.
inline const unsigned char* view_data(const tinygltf::Model& model, int view, size_t offset, size_t stride,
                                      size_t count, size_t elem_size, std::string& err) {
    if (view < 0 || static_cast<size_t>(view) >= model.bufferViews.size()) {
        err = "bufferView " + std::to_string(view) + " does not exist";
        return nullptr;
    }
    const tinygltf::BufferView& bv = model.bufferViews[view];
    if (bv.buffer < 0 || static_cast<size_t>(bv.buffer) >= model.buffers.size()) {
        err = "bufferView " + std::to_string(view) + " names a missing buffer";
        return nullptr;
    }
    const std::vector<unsigned char>& data = model.buffers[bv.buffer].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset) {
        err = "bufferView " + std::to_string(view) + " lies outside its buffer (" + std::to_string(data.size()) +
              " bytes)";
        return nullptr;
    }
    if (count == 0) return data.data() + bv.byteOffset;
    const size_t need = offset + stride * (count - 1) + elem_size;
    if (need < offset || need > bv.byteLength) {
        err = "needs " + std::to_string(need) + " bytes of bufferView " + std::to_string(view) + " (" +
              std::to_string(bv.byteLength) + " bytes)";
        return nullptr;
    }
    return data.data() + bv.byteOffset + offset;
}

/// Reads accessor `index` (which must have `comps` components) into out (count * comps values).
/// Out is float (attributes) or uint32_t (indices; float components rejected).
template <class Out>
inline Status read_accessor(const tinygltf::Model& model, int index, int comps, std::vector<Out>& out,
                            const std::string& where) {
    const std::string at = where + ": accessor " + std::to_string(index) + ": ";
    if (index < 0 || static_cast<size_t>(index) >= model.accessors.size())
        return Status::error(where + ": accessor " + std::to_string(index) + " does not exist");
    const tinygltf::Accessor& a = model.accessors[index];
    const int csize = component_size(a.componentType);
    if (csize == 0) return Status::error(at + "unknown componentType " + std::to_string(a.componentType));
    if (tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type)) != comps)
        return Status::error(at + "expected " + std::to_string(comps) + " components per element");
    if (a.count > (size_t{1} << 31)) return Status::error(at + "count too large");
    const size_t elem = static_cast<size_t>(csize) * static_cast<size_t>(comps);
    out.assign(a.count * static_cast<size_t>(comps), Out{});

    if (a.bufferView >= 0) {
        if (static_cast<size_t>(a.bufferView) >= model.bufferViews.size())
            return Status::error(at + "bufferView " + std::to_string(a.bufferView) + " does not exist");
        const tinygltf::BufferView& bv = model.bufferViews[static_cast<size_t>(a.bufferView)];
        if (bv.byteStride != 0 && bv.byteStride < elem)
            return Status::error(at + "byteStride smaller than one element");
        const size_t stride = bv.byteStride != 0 ? bv.byteStride : elem;
        std::string err;
        const unsigned char* p = view_data(model, a.bufferView, a.byteOffset, stride, a.count, elem, err);
        if (!p) return Status::error(at + err);
        if (!copy_any(a.componentType, p, stride, a.count, comps, a.normalized, out.data()))
            return Status::error(at + "component type not allowed here");
    }

    if (a.sparse.isSparse) {
        const size_t n = static_cast<size_t>(std::max(a.sparse.count, 0));
        const int isize = component_size(a.sparse.indices.componentType);
        if (isize == 0 || a.sparse.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
            return Status::error(at + "sparse indices have an invalid componentType");
        std::string err;
        const unsigned char* ip = view_data(model, a.sparse.indices.bufferView,
                                            static_cast<size_t>(std::max(a.sparse.indices.byteOffset, 0)),
                                            static_cast<size_t>(isize), n, static_cast<size_t>(isize), err);
        if (!ip) return Status::error(at + "sparse indices: " + err);
        const unsigned char* vp = view_data(model, a.sparse.values.bufferView,
                                            static_cast<size_t>(std::max(a.sparse.values.byteOffset, 0)), elem, n,
                                            elem, err);
        if (!vp) return Status::error(at + "sparse values: " + err);
        std::vector<uint32_t> targets(n);
        copy_any(a.sparse.indices.componentType, ip, static_cast<size_t>(isize), n, 1, false, targets.data());
        std::vector<Out> values(n * static_cast<size_t>(comps));
        if (!copy_any(a.componentType, vp, elem, n, comps, a.normalized, values.data()))
            return Status::error(at + "component type not allowed here");
        for (size_t i = 0; i < n; ++i) {
            if (targets[i] >= a.count) return Status::error(at + "sparse index out of range");
            std::copy_n(values.begin() + static_cast<std::ptrdiff_t>(i * comps), comps,
                        out.begin() + static_cast<std::ptrdiff_t>(targets[i] * static_cast<size_t>(comps)));
        }
    }
    return Status::success();
}

} // namespace kiln::compiler::gltf
