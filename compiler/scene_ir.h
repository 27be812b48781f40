#pragma once
/// \file
/// The compiler's in-memory scene: what the front ends (course JSON, glTF, OBJ, PLY) produce and the
/// BVH builder and emitter consume. Build layout, not file layout: geometry is in input order here;
/// the emitter reorders it into BVH-leaf order.

#include "format/kiln_format.h"

#include <cstdint>
#include <string>
#include <vector>

namespace kiln::compiler {

struct MaterialIR {
    std::string name;
    format::Material material{}; ///< string ids and texture ids are filled in by the emitter
};

/// One texture with its whole mip chain, ready to emit. `info.mip_offsets` are relative to `pixels`;
/// the emitter rebases them into the TexturePixels section. String ids are filled in by the emitter.
struct TextureIR {
    std::string name;
    std::string source_file;
    format::TextureInfo info{};
    std::vector<uint8_t> pixels; ///< levels packed, each at a multiple of format::kMipAlignment
    uint64_t hash = 0;           ///< of level 0, size, format and wrap modes (deduplication)
};

/// One environment map as read (level 0 only); the emitter bakes the mip chain and the sampling
/// tables (compiler/environment_import.h). String ids are filled in by the emitter.
struct EnvironmentIR {
    std::string name;        ///< file base name (what `kiln-render --env NAME` matches)
    std::string source_file;
    uint32_t width = 0;
    uint32_t height = 0;
    std::vector<float> texels; ///< width * height RGB floats, row-major from the top-left texel
    float intensity = 1.0f;
    float world_from_env[9] = {1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f};
    bool scene_default = false; ///< the scene's own EnvironmentMap (rendered unless --env picks another)
};

struct ObjectIR {
    format::ObjectKind kind = format::ObjectKind::Box;
    std::string name;        ///< "Objects/3", "GLTF/0", or "<file>#<node name>"
    std::string source_file; ///< mesh path, empty for analytic shapes
    uint32_t material = format::kNone;
    uint32_t triangle_count = 0;
    uint32_t dropped_triangles = 0;
};

/// Everything a compile produces before the BVH: world-space geometry and the settings.
struct SceneIR {
    format::SceneSettings settings{}; ///< string ids are filled in by the emitter
    std::string output_name;          ///< Camera/FILE
    std::string source_file;          ///< the scene file

    std::vector<MaterialIR> materials;
    /// Textures referenced by material texture ids; identical ones are stored once.
    std::vector<TextureIR> textures;
    std::vector<ObjectIR> objects;
    /// Analytic primitives with both transforms and world bounds set; `object` indexes `objects`.
    std::vector<format::AnalyticPrimitive> analytics;
    /// World-space triangles; attributes parallel to positions (normals unit length, world space).
    std::vector<format::TrianglePositions> triangle_positions;
    std::vector<format::TriangleAttributes> triangle_attributes;
    /// Empty, or parallel to triangle_positions (only scenes with normal maps / vertex colours).
    std::vector<format::TriangleTangents> triangle_tangents;
    std::vector<format::TriangleColors> triangle_colors;
    /// Empty, or parallel to triangle_positions: the second uv set (glTF TEXCOORD_1), kept when a
    /// material reads it (Material::uv_sets).
    std::vector<format::TriangleUvSet1> triangle_uv1;
    /// The scene's EnvironmentMap first (if any), then the maps of `kiln-compile --env`.
    std::vector<EnvironmentIR> environments;

    std::vector<std::string> warnings;
};

} // namespace kiln::compiler
