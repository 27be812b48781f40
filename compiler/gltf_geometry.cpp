#include "compiler/gltf_geometry.h"

#include "compiler/gltf_accessor.h"

#include <glm/glm.hpp>

#include <cstring>

namespace kiln::compiler::gltf {

namespace {

int attribute(const tinygltf::Primitive& prim, const char* name) {
    const auto it = prim.attributes.find(name);
    return it == prim.attributes.end() ? -1 : it->second;
}

/// COLOR_0 (VEC3 or VEC4; float or normalised integers) into md.colors, alpha 1 for VEC3.
Status read_colors(const tinygltf::Model& model, int accessor, size_t vcount, const std::string& where,
                   std::vector<float>& floats, MeshData& md) {
    const std::string at = where + "/attributes/COLOR_0";
    if (accessor < 0 || static_cast<size_t>(accessor) >= model.accessors.size())
        return Status::error(at + ": accessor " + std::to_string(accessor) + " does not exist");
    const int comps = model.accessors[static_cast<size_t>(accessor)].type == TINYGLTF_TYPE_VEC3 ? 3 : 4;
    KILN_TRY(read_accessor(model, accessor, comps, floats, at));
    if (floats.size() != vcount * static_cast<size_t>(comps)) return Status::error(at + ": count differs from POSITION");
    md.colors.resize(vcount);
    for (size_t i = 0; i < vcount; ++i) {
        const float* c = floats.data() + i * static_cast<size_t>(comps);
        md.colors[i] = glm::vec4(c[0], c[1], c[2], comps == 4 ? c[3] : 1.0f);
    }
    return Status::success();
}

/// A per-vertex attribute of `comps` floats (NORMAL, TEXCOORD_0, TANGENT) into `to`, when the
/// primitive has it.
template <class Vec>
Status read_vertex_attribute(const tinygltf::Model& model, int accessor, const char* name, size_t vcount,
                             const std::string& where, std::vector<float>& floats, std::vector<Vec>& to) {
    if (accessor < 0) return Status::success();
    constexpr int comps = static_cast<int>(sizeof(Vec) / sizeof(float));
    const std::string at = where + "/attributes/" + name;
    KILN_TRY(read_accessor(model, accessor, comps, floats, at));
    if (floats.size() != vcount * comps) return Status::error(at + ": count differs from POSITION");
    to.resize(vcount);
    std::memcpy(to.data(), floats.data(), vcount * sizeof(Vec));
    return Status::success();
}

/// Triangle list of one primitive (corners into the primitive's vertices) for modes 4, 5 and 6.
void build_triangles(int mode, const std::vector<uint32_t>& idx, std::vector<uint32_t>& tris) {
    tris.clear();
    const size_t n = idx.size();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
        tris.assign(idx.begin(), idx.begin() + static_cast<std::ptrdiff_t>(n - n % 3));
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
        for (size_t i = 2; i < n; ++i) {
            // glTF 2.0 spec 3.7.2.1: triangle i is (i, i+1, i+2) for even i, (i+1, i, i+2) for odd.
            const bool odd = (i - 2) % 2 == 1;
            tris.push_back(idx[odd ? i - 1 : i - 2]);
            tris.push_back(idx[odd ? i - 2 : i - 1]);
            tris.push_back(idx[i]);
        }
    } else if (mode == TINYGLTF_MODE_TRIANGLE_FAN) {
        for (size_t i = 2; i < n; ++i) {
            tris.push_back(idx[i - 1]);
            tris.push_back(idx[i]);
            tris.push_back(idx[0]);
        }
    }
}

} // namespace

PrimitiveGeometry::Key PrimitiveGeometry::key_of(const tinygltf::Primitive& prim, int mode) const {
    return {mode,
            attribute(prim, "POSITION"),
            attribute(prim, "NORMAL"),
            attribute(prim, "TEXCOORD_0"),
            attribute(prim, "TANGENT"),
            attribute(prim, "COLOR_0"),
            prim.indices};
}

Status PrimitiveGeometry::read_attributes(const tinygltf::Primitive& prim, int mode, const std::string& where,
                                          MeshData& md) {
    const Key key = key_of(prim, mode);
    KILN_TRY(read_accessor(model_, key[1], 3, floats_, where + "/attributes/POSITION"));
    const size_t vcount = floats_.size() / 3;
    if (vcount == 0) return Status::success(); // an empty primitive has no triangles (fuzz finding 7)
    md.positions.resize(vcount);
    std::memcpy(md.positions.data(), floats_.data(), vcount * sizeof(glm::vec3));
    KILN_TRY(read_vertex_attribute(model_, key[2], "NORMAL", vcount, where, floats_, md.normals));
    KILN_TRY(read_vertex_attribute(model_, key[3], "TEXCOORD_0", vcount, where, floats_, md.uvs));
    KILN_TRY(read_vertex_attribute(model_, key[4], "TANGENT", vcount, where, floats_, md.tangents));
    if (key[5] >= 0) KILN_TRY(read_colors(model_, key[5], vcount, where, floats_, md));
    if (prim.indices >= 0) {
        KILN_TRY(read_accessor(model_, prim.indices, 1, corners_, where + "/indices"));
        for (uint32_t i : corners_)
            if (i >= vcount)
                return Status::error(where + "/indices: index " + std::to_string(i) + " out of range (" +
                                     std::to_string(vcount) + " vertices)");
    } else {
        corners_.resize(vcount);
        for (size_t i = 0; i < vcount; ++i) corners_[i] = static_cast<uint32_t>(i);
    }
    build_triangles(mode, corners_, md.indices);
    return Status::success();
}

Status PrimitiveGeometry::read(const tinygltf::Primitive& prim, int mode, const std::string& where,
                               std::shared_ptr<const MeshData>& out) {
    const Key key = key_of(prim, mode);
    if (const auto it = read_.find(key); it != read_.end()) {
        out = it->second;
        return Status::success();
    }
    MeshData md;
    KILN_TRY(read_attributes(prim, mode, where, md));
    out = md.positions.empty() ? nullptr : std::make_shared<const MeshData>(std::move(md));
    read_.emplace(key, out);
    return Status::success();
}

std::shared_ptr<const MeshData> PrimitiveGeometry::with_tangents(const std::shared_ptr<const MeshData>& geometry,
                                                                 bool want_tangents) {
    if (!want_tangents) return geometry;
    std::shared_ptr<const MeshData>& copy = with_tangents_[geometry.get()];
    if (copy == nullptr) {
        auto md = std::make_shared<MeshData>(*geometry);
        md->want_tangents = true;
        copy = std::move(md);
    }
    return copy;
}

} // namespace kiln::compiler::gltf
