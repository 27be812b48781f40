#pragma once
/// \file
/// A glTF primitive's geometry (POSITION, NORMAL, TEXCOORD_0, TANGENT, COLOR_0, the indices and
/// the triangle mode) read into a MeshData once per import: the primitives of other meshes that
/// name the same accessors with the same mode share it. MetalRoughSpheres places 98 meshes of one
/// sphere, each with its own material; reading and copying the sphere 98 times was four fifths of
/// its import (spheres1m). Internal to compiler/mesh_gltf.cpp.

#include "compiler/mesh_data.h"
#include "format/status.h"

#include <tiny_gltf.h>

#include <array>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace kiln::compiler::gltf {

class PrimitiveGeometry {
  public:
    explicit PrimitiveGeometry(const tinygltf::Model& model) : model_(model) {}

    /// The geometry of `prim` (`mode` TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN; its POSITION
    /// attribute present), read on its accessors' first use; null for a primitive without
    /// vertices. `where` names the primitive in errors. A primitive whose accessors were read
    /// before gets the same data without an error check again: reading the same accessors gives
    /// the same result.
    Status read(const tinygltf::Primitive& prim, int mode, const std::string& where,
                std::shared_ptr<const MeshData>& out);

    /// `geometry` itself when `want_tangents` is false; else a copy with MeshData::want_tangents
    /// set, made once per geometry.
    std::shared_ptr<const MeshData> with_tangents(const std::shared_ptr<const MeshData>& geometry, bool want_tangents);

  private:
    /// mode, POSITION, NORMAL, TEXCOORD_0, TANGENT, COLOR_0 and indices accessors (-1: none).
    using Key = std::array<int, 7>;
    Key key_of(const tinygltf::Primitive& prim, int mode) const;
    Status read_attributes(const tinygltf::Primitive& prim, int mode, const std::string& where, MeshData& md);

    const tinygltf::Model& model_;
    std::map<Key, std::shared_ptr<const MeshData>> read_;
    std::map<const MeshData*, std::shared_ptr<const MeshData>> with_tangents_;
    std::vector<float> floats_;
    std::vector<uint32_t> corners_;
};

} // namespace kiln::compiler::gltf
