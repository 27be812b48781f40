#pragma once
/// \file
/// The compiler's in-memory scene: what the front ends (course JSON, glTF, OBJ, PLY) produce and the
/// BVH builder and emitter consume. Build layout, not file layout: geometry is in input order here;
/// the emitter reorders it into BVH-leaf order.

#include "compiler/compile_cache.h"
#include "compiler/mesh_data.h"
#include "format/kiln_format.h"
#include "format/section_piece.h"

#include <glm/glm.hpp>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace kiln::compiler {

class CompileCache;
struct BlasSections;

struct MaterialIR {
    std::string name;
    format::Material material{}; ///< string ids and texture ids are filled in by the emitter
};

/// One texture with its whole mip chain, ready to emit. `info.mip_offsets` are relative to the
/// chain's first byte; the emitter rebases them into the TexturePixels section. String ids are
/// filled in by the emitter.
struct TextureIR {
    std::string name;
    std::string source_file;
    format::TextureInfo info{};
    std::vector<uint8_t> pixels; ///< levels packed, each at a multiple of format::kMipAlignment
    /// The same chain read back from the compile cache instead (pixels empty): level 0 in its
    /// decoded-image entry, the padding to level 1, the levels below in the mip entry; views into
    /// mapped entries that `backing` keeps, written out without a copy.
    std::vector<format::SectionPiece> pieces;
    std::vector<std::shared_ptr<const void>> backing;
    uint64_t hash = 0;           ///< of level 0, size, format and wrap modes (deduplication)

    /// The chain as the pieces it is stored in (one for `pixels`), for the writer.
    std::vector<format::SectionPiece> stored_pieces() const {
        if (pieces.empty()) return {std::span<const uint8_t>(pixels)};
        return pieces;
    }
    /// The chain as the spans it is stored in (one for `pixels`).
    std::vector<std::span<const uint8_t>> chain() const {
        std::vector<std::span<const uint8_t>> out;
        for (const format::SectionPiece& p : stored_pieces()) out.push_back(p.bytes);
        return out;
    }
    uint64_t chain_size() const {
        uint64_t n = pixels.size();
        for (const format::SectionPiece& p : pieces) n += p.bytes.size();
        return n;
    }
    /// The chain's byte at `offset` (< chain_size()).
    uint8_t byte_at(uint64_t offset) const {
        for (const std::span<const uint8_t> p : chain()) {
            if (offset < p.size()) return p[static_cast<size_t>(offset)];
            offset -= p.size();
        }
        return 0;
    }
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

/// Triangle arrays in the file's layout, parallel to `positions` (tangents, colours and second uvs
/// either empty or parallel): a unique mesh's object-space triangles (MeshIR).
struct TriangleArrays {
    std::vector<format::TrianglePositions> positions;
    std::vector<format::TriangleAttributes> attributes;
    std::vector<format::TriangleTangents> tangents;
    std::vector<format::TriangleColors> colors;
    std::vector<format::TriangleUvSet1> uv1;
};

/// One part of a parsed mesh: its object-space triangles and the material of those that name none.
/// The triangles are shared and never changed once parsed: glTF meshes that name the same
/// accessors with other materials (MetalRoughSpheres' 98 spheres) hold one MeshData, read once.
struct MeshPartIR {
    std::shared_ptr<const MeshData> data;
    uint32_t material = format::kNone;
};

/// A mesh as a front end parsed it, before placement (compiler/instancing.h): kept so that a file
/// named again with the same import settings is placed without being read again, and so that a
/// mesh placed several times can become one Blas.
struct MeshSourceIR {
    std::string key;          ///< file, import settings and glTF mesh: what makes two reads the same
    std::string name;         ///< the Blas name (the file, `#mesh` for glTF)
    std::string part_name;    ///< OBJ/PLY object part name (add_file_object)
    uint32_t object_material = format::kNone; ///< ObjectIR::material of its placements
    std::vector<MeshPartIR> parts;
    uint32_t placement_count = 0;
};

/// One placement of a MeshSourceIR. With instancing off it is appended to the world triangles at
/// once ([world_begin, world_end)). With instancing on every placement waits for
/// resolve_instancing, which turns every mesh placed twice or more into a Blas and Instances and
/// flattens the rest: a source's first placement into its slot (world_begin: the world triangle
/// count when it was placed, so the triangles keep the order importing gave them), later ones
/// after all others.
struct PlacementIR {
    uint32_t source = 0;
    glm::mat4 world_from_object{1.0f};
    uint32_t object = format::kNone; ///< index into SceneIR::objects
    /// The material of its triangles in place of each part's `material` (a PLY file read once and
    /// placed with another MATERIAL), or kNone.
    uint32_t material = format::kNone;
    bool flattened = false;          ///< its triangles are in the world arrays
    bool first = false;              ///< instancing on: the first placement of its source
    bool keeps_triangles = false;    ///< first: some triangle is not degenerate under its transform
    size_t world_begin = 0, world_end = 0;
};

/// A unique mesh stored once (a Blas): object-space triangles in input order (the emitter puts
/// them in its tree's leaf order), or its sections as the file stores them when the compile cache
/// has them (then `triangles` stays empty and nothing is built for it).
struct MeshIR {
    std::string name;
    TriangleArrays triangles;
    uint64_t hash = 0;            ///< content hash of the parsed object-space arrays
    uint32_t triangle_count = 0;  ///< its rows (those of `triangles`, or of `sections` before ordering)
    uint32_t dropped = 0;         ///< degenerate triangles left out of its rows
    float bounds_min[3] = {}, bounds_max[3] = {}; ///< its rows' object-space bounds
    /// With a compile cache: the key its blas-sections entry has (`has_sections_key`), and that
    /// entry's content on a hit.
    bool has_sections_key = false;
    CacheKey sections_key;
    std::shared_ptr<const BlasSections> sections;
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

    /// Instancing (compiler/instancing.h). `instancing` false flattens every placement into the
    /// world triangles as it is imported: the default for callers of the loaders and importers
    /// alone; compile_scene sets it from CompileOptions::instancing (`--instancing`, default auto)
    /// and runs resolve_instancing.
    bool instancing = false;
    std::vector<MeshSourceIR> mesh_sources;
    std::vector<PlacementIR> placements;
    /// After resolve_instancing: the meshes stored once, and their placements with matrices,
    /// world bounds, flags, material override and object set; `blas` indexes `meshes`.
    std::vector<MeshIR> meshes;
    std::vector<format::Instance> instances;

    /// The compile cache (compiler/compile_cache.h) the importers and the emitter go through, or
    /// null: every product is computed.
    CompileCache* cache = nullptr;

    std::vector<std::string> warnings;
};

} // namespace kiln::compiler
