#pragma once
/// \file
/// The `.kiln` file layout, version 1. Plain structs only: fixed-width fields, no pointers, every
/// link a byte offset or an element index. `format/SPEC.md` holds the byte table of every struct;
/// edit both in the same commit. Usable from CUDA device code (no STL beyond <cstdint>).

#include <cstddef>
#include <cstdint>

namespace kiln::format {

/// Layout version of the file, kept apart from the tool's release version (KILN_VERSION).
/// Major: layout/ABI change; readers reject another major.
/// Minor: new section kinds or flags; readers accept a newer minor and skip what they do not know.
inline constexpr uint16_t kVersionMajor = 1;
inline constexpr uint16_t kVersionMinor = 5;

/// "KILN\r\n\x1a\n": the PNG trick, so text-mode transfers and truncated copies are caught early.
inline constexpr uint8_t kMagic[8] = {'K', 'I', 'L', 'N', '\r', '\n', 0x1a, '\n'};

/// Every section starts at a multiple of this.
inline constexpr uint64_t kSectionAlignment = 64;
/// Sections at least kLargeSectionBytes long start at a multiple of kPageAlignment, so the runtime
/// can upload them straight from the mapping.
inline constexpr uint64_t kPageAlignment = 4096;
inline constexpr uint64_t kLargeSectionBytes = 64 * 1024;

/// Sentinel for "no string" / "no index".
inline constexpr uint32_t kNone = 0xffffffffu;

/// The fixed header at byte 0.
struct FileHeader {
    uint8_t magic[8];              ///< kMagic
    uint16_t version_major;        ///< kVersionMajor of the writer
    uint16_t version_minor;        ///< kVersionMinor of the writer
    uint32_t header_size;          ///< sizeof(FileHeader)
    uint64_t file_size;            ///< total bytes of the file
    uint32_t section_count;        ///< entries in the section table
    uint32_t section_entry_size;   ///< sizeof(SectionEntry)
    uint64_t section_table_offset; ///< byte offset of the table (64-aligned)
    uint64_t section_table_checksum; ///< xxHash64 (seed 0) of the table's bytes
    uint32_t flags;                ///< reserved, 0
    uint32_t reserved;             ///< 0
    uint64_t header_checksum;      ///< xxHash64 (seed 0) of bytes [0, 56) of this header

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const FileHeader&, const FileHeader&) = default;
};
static_assert(sizeof(FileHeader) == 64 && alignof(FileHeader) == 8);
static_assert(offsetof(FileHeader, header_checksum) == 56);

/// Section kinds. Values are never reused; new kinds bump the minor version.
enum class SectionKind : uint32_t {
    SceneSettings = 1,       ///< one SceneSettings
    Materials = 2,           ///< Material[]
    AnalyticPrimitives = 3,  ///< AnalyticPrimitive[] in BVH-leaf order
    TrianglePositions = 4,   ///< TrianglePositions[] in BVH-leaf order (hot)
    TriangleAttributes = 5,  ///< TriangleAttributes[] parallel to TrianglePositions (cold)
    BvhNodes = 6,            ///< BvhNode[]; node 0 is the root, node 1 is padding
    StringTable = 7,         ///< NUL-terminated UTF-8 strings; a string id is a byte offset
    Objects = 8,             ///< ObjectInfo[], one per scene object (diagnostics, kiln-dump)
    Lights = 9,              ///< Light[], every emissive primitive
    BvhInfo = 10,            ///< one BvhInfo: build parameters and cost of the tree
    Textures = 11,           ///< TextureInfo[] (minor 1)
    TexturePixels = 12,      ///< bytes: every texture's mip levels, each level 16-byte aligned (minor 1)
    // Minor 2. Reserved here so the features being added in parallel do not collide; each kind's
    // struct, validation and SPEC.md table arrive with its feature.
    Environments = 13,       ///< EnvironmentMap[] (issue 6)
    EnvironmentData = 14,    ///< bytes: environment mip chains and sampling tables (issue 6)
    LightSampling = 15,      ///< LightAlias[] parallel to Lights; Lights then sorted by (kind, index) (issue 6)
    WideBvhNodes = 16,       ///< WideBvhNode[]: 8-wide compressed BVH over the binary tree's leaves (minor 2)
    TriangleTangents = 17,   ///< TriangleTangents[] parallel to TriangleAttributes (minor 2)
    TriangleColors = 18,     ///< TriangleColors[] parallel to TriangleAttributes (minor 2)
    TriangleUvSet1 = 19,     ///< TriangleUvSet1[] parallel to TriangleAttributes: glTF TEXCOORD_1 (minor 3)
    TraceBvhNodes = 20,      ///< TraceNode[]: the binary tree in the GPU trace layout, both child boxes per node (minor 4)
    // Minor 5: instancing (two-level BVH).
    Instances = 21,          ///< Instance[]: placements of bottom-level meshes, in world-tree leaf order (minor 5)
    Blas = 22,               ///< Blas[]: one bottom-level acceleration structure per unique mesh (minor 5)
};

/// Whether this reader knows (validates and uses) sections of kind `kind`. A feature adds its
/// kind here together with its validation.
constexpr bool is_known_section_kind(uint32_t kind) {
    switch (static_cast<SectionKind>(kind)) {
    case SectionKind::SceneSettings:
    case SectionKind::Materials:
    case SectionKind::AnalyticPrimitives:
    case SectionKind::TrianglePositions:
    case SectionKind::TriangleAttributes:
    case SectionKind::BvhNodes:
    case SectionKind::StringTable:
    case SectionKind::Objects:
    case SectionKind::Lights:
    case SectionKind::BvhInfo:
    case SectionKind::Textures:
    case SectionKind::TexturePixels:
    case SectionKind::TriangleTangents:
    case SectionKind::TriangleColors:
    case SectionKind::TriangleUvSet1:
    case SectionKind::Environments:
    case SectionKind::EnvironmentData:
    case SectionKind::LightSampling:
    case SectionKind::WideBvhNodes:
    case SectionKind::TraceBvhNodes:
    case SectionKind::Instances:
    case SectionKind::Blas: return true;
    default: return false;
    }
}

/// SectionEntry::flags bits.
enum SectionFlags : uint32_t {
    kSectionRequired = 1u << 0, ///< a reader that does not know this kind must reject the file
};

/// SectionEntry::compression values.
enum class Compression : uint32_t {
    None = 0,
    Zstd = 1, ///< one independent zstd frame holding the whole section
};

/// One row of the section table.
struct SectionEntry {
    uint32_t kind;              ///< SectionKind
    uint32_t flags;             ///< SectionFlags
    uint64_t offset;            ///< byte offset in the file, multiple of kSectionAlignment
    uint64_t stored_size;       ///< bytes in the file (compressed size when compressed)
    uint64_t uncompressed_size; ///< bytes after decompression (== stored_size when uncompressed)
    uint64_t element_count;     ///< number of elements
    uint32_t element_stride;    ///< bytes per element; uncompressed_size == count * stride
    uint32_t compression;       ///< Compression
    uint64_t checksum;          ///< xxHash64 (seed 0) of the stored bytes
    uint32_t alignment;         ///< alignment the writer used for `offset` (64 or 4096)
    uint32_t reserved;          ///< 0

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const SectionEntry&, const SectionEntry&) = default;
};
static_assert(sizeof(SectionEntry) == 64 && alignof(SectionEntry) == 8);

/// Scene-wide settings: camera, image and sampling defaults.
struct SceneSettings {
    uint32_t width;           ///< RES[0]
    uint32_t height;          ///< RES[1]
    uint32_t samples_per_pixel; ///< ITERATIONS
    uint32_t max_depth;       ///< DEPTH: intersections per path, the camera ray's hit included
    float eye[3];             ///< EYE
    float fovy_degrees;       ///< FOVY, the *half* angle: the top image edge is at tan(FOVY)
    float lookat[3];          ///< LOOKAT
    float lens_radius;        ///< thin-lens radius, 0 = pinhole
    float up[3];              ///< UP (as written; the runtime orthonormalises)
    float focal_distance;     ///< distance to the plane in focus (> 0)
    float bounds_min[3];      ///< world bounds of all primitives
    uint32_t output_name;     ///< string id of FILE (base name of the output image)
    float bounds_max[3];
    uint32_t source_file;     ///< string id of the scene file compiled
    uint32_t generator;       ///< string id of "kiln-compile <version>"
    uint32_t flags;           ///< reserved, 0
    uint32_t reserved[2];     ///< 0

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const SceneSettings&, const SceneSettings&) = default;
};
static_assert(sizeof(SceneSettings) == 112 && alignof(SceneSettings) == 4);

/// Material models. One model for course-dialect and glTF materials.
enum class MaterialType : uint32_t {
    Diffuse = 0,      ///< Lambertian, cosine-weighted sampling
    Emitting = 1,     ///< pure emitter (both sides): ends the path
    Specular = 2,     ///< perfect mirror tinted by base_color
    Transmissive = 3, ///< Snell refraction against air, total internal reflection
    Dielectric = 4,   ///< Fresnel reflection/refraction; reflection_odds picks the lobe if >= 0
    Pbr = 5,          ///< GGX metal-roughness (Trowbridge-Reitz, Smith, Schlick)
};
inline constexpr uint32_t kMaterialTypeCount = 6;

/// Material::flags bits.
enum MaterialFlags : uint32_t {
    kMaterialDoubleSided = 1u << 0,
};

/// Material::uv_sets bits, one per texture slot: set = the slot's texture is looked up with the
/// second uv set (section TriangleUvSet1, glTF TEXCOORD_1); clear = with TriangleAttributes' uvs.
enum MaterialUvSetBits : uint32_t {
    kUvSet1BaseColor = 1u << 0,  ///< base_color_texture (and its alpha)
    kUvSet1MetalRough = 1u << 1, ///< metal_rough_texture
    kUvSet1Normal = 1u << 2,     ///< normal_texture
    kUvSet1Emission = 1u << 3,   ///< emission_texture
};
inline constexpr uint32_t kUvSet1AllSlots = 0xfu;

/// Material::alpha_mode values (glTF alphaMode). Coverage alpha = base_alpha x base-colour texture
/// alpha x COLOR_0 alpha.
enum class AlphaMode : uint32_t {
    Opaque = 0, ///< alpha ignored
    Mask = 1,   ///< a hit with alpha < alpha_cutoff is not a hit (closest and any-hit traversal)
    Blend = 2,  ///< a hit is kept with probability alpha (stochastic opacity, in traversal)
};
inline constexpr uint32_t kAlphaModeCount = 3;

/// One material. Texture ids index the Textures section, or are kNone.
struct Material {
    uint32_t type;            ///< MaterialType
    float base_color[3];      ///< RGB, linear
    float emission[3];        ///< RGB * EMITTANCE, linear radiance
    float ior;                ///< index of refraction (inside / outside), > 0
    float roughness;          ///< perceptual roughness in [0, 1]
    float metallic;           ///< [0, 1]
    float reflection_odds;    ///< Dielectric: probability of picking reflection; < 0 = Fresnel
    float transmission;       ///< [0, 1] (TRANSMISSIVE)
    uint32_t name;            ///< string id
    uint32_t flags;           ///< MaterialFlags
    uint32_t base_color_texture;  ///< texture id or kNone
    uint32_t metal_rough_texture; ///< texture id or kNone
    uint32_t normal_texture;      ///< texture id or kNone
    uint32_t emission_texture;    ///< texture id or kNone
    float normal_scale;       ///< glTF normalTexture.scale
    float alpha_cutoff;       ///< glTF alphaCutoff (alpha_mode Mask)
    uint32_t alpha_mode;      ///< AlphaMode (minor 2; 0 = Opaque in older files)
    float base_alpha;         ///< glTF baseColorFactor alpha (minor 2)
    uint32_t uv_sets;         ///< MaterialUvSetBits (minor 3; 0 = every slot uses the first uv set)
    uint32_t reserved[5];     ///< 0

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const Material&, const Material&) = default;
};
static_assert(sizeof(Material) == 112 && alignof(Material) == 4);

/// Analytic primitive shapes.
enum class AnalyticType : uint32_t {
    Sphere = 0, ///< radius 0.5 at the object origin
    Box = 1,    ///< the cube [-0.5, 0.5]^3
};

/// A sphere or box, with both transforms precomputed. Matrices are 3x4 row-major: the affine part of
/// M = T * Rx * Ry * Rz * S (column vectors), i.e. p_world = M[0..2][0..2] * p_object + M[.][3].
struct AnalyticPrimitive {
    float world_from_object[12];
    float object_from_world[12];
    float bounds_min[3];     ///< world-space bounds
    uint32_t type;           ///< AnalyticType
    float bounds_max[3];
    uint32_t material;       ///< index into Materials
    uint32_t object;         ///< index into Objects
    uint32_t reserved[3];    ///< 0

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const AnalyticPrimitive&, const AnalyticPrimitive&) = default;
};
static_assert(sizeof(AnalyticPrimitive) == 144 && alignof(AnalyticPrimitive) == 4);

/// Hot triangle data: world-space vertices, one float4 each (w = 0), for 16-byte loads.
struct TrianglePositions {
    float p0[3];
    float pad0;
    float p1[3];
    float pad1;
    float p2[3];
    float pad2;

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const TrianglePositions&, const TrianglePositions&) = default;
};
static_assert(sizeof(TrianglePositions) == 48 && alignof(TrianglePositions) == 4);

/// Cold triangle data, parallel to TrianglePositions: world-space shading normals (unit length),
/// texture coordinates and the material.
struct TriangleAttributes {
    float n0[3];
    float n1[3];
    float n2[3];
    float uv0[2];
    float uv1[2];
    float uv2[2];
    uint32_t material;   ///< index into Materials

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const TriangleAttributes&, const TriangleAttributes&) = default;
};
static_assert(sizeof(TriangleAttributes) == 64 && alignof(TriangleAttributes) == 4);

/// Deepest root-to-leaf path a valid tree may have (levels below the root); traversal stacks are
/// sized by it and the reader rejects deeper trees.
inline constexpr uint32_t kMaxBvhDepth = 64;

/// BvhNode::count bit that marks a leaf over AnalyticPrimitives instead of triangles.
inline constexpr uint32_t kLeafAnalyticBit = 0x80000000u;
/// BvhNode::count bit that marks a leaf over Instances (minor 5; only in the world tree). Never
/// set together with kLeafAnalyticBit.
inline constexpr uint32_t kLeafInstanceBit = 0x40000000u;
inline constexpr uint32_t kLeafCountMask = 0x3fffffffu;

/// A 32-byte binary BVH node. Interior (count == 0): children are `first` and `first + 1`, always an
/// even index, so a sibling pair shares one 64-byte line. Leaf (count != 0): primitives
/// [first, first + (count & kLeafCountMask)) of TrianglePositions, of AnalyticPrimitives when
/// kLeafAnalyticBit is set, or of Instances when kLeafInstanceBit is set. Nodes are in depth-first
/// order, sibling pairs adjacent; node 1 is padding. With instancing (minor 5) the array holds the
/// world tree first (root 0) and then every Blas's tree in Blas order, each starting at an even
/// index with its own padding node after the root; every `first` is an absolute index.
struct BvhNode {
    float bounds_min[3];
    uint32_t first;
    float bounds_max[3];
    uint32_t count;

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const BvhNode&, const BvhNode&) = default;
};
static_assert(sizeof(BvhNode) == 32 && alignof(BvhNode) == 4);

/// How the tree was built and what it costs (for comparing builders on one number).
struct BvhInfo {
    uint32_t builder;          ///< 0 = binned SAH, 1 = full-sweep SAH, 2 = SBVH (spatial splits)
    uint32_t bin_count;
    uint32_t max_leaf_size;
    /// Levels below the root of the deepest leaf of BvhNodes (0: a single leaf); traversal stacks
    /// are sized by it. Minor 4 (reserved, 0, before: readers then assume kMaxBvhDepth). With
    /// instancing: the deepest of the world tree and every Blas tree (each level's stack holds it).
    uint32_t depth;
    float traversal_cost;      ///< SAH constant C_t per interior node visited
    float intersection_cost;   ///< SAH constant C_i per primitive tested
    float sah_cost;            ///< SAH cost of the tree with those constants, relative to the root area
    float build_seconds;
    /// End-Point Overlap (Aila, Karras, Laine 2013) with the same constants; valid when flags has
    /// kBvhInfoHasEpo, else 0.
    float epo_cost;
    uint32_t triangle_refs;    ///< triangles referenced by leaves (= TrianglePositions count)
    uint32_t unique_triangles; ///< input triangles; < triangle_refs when SBVH duplicated some
    uint32_t flags;            ///< BvhInfoFlags
    uint32_t reserved[4];

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const BvhInfo&, const BvhInfo&) = default;
};
static_assert(sizeof(BvhInfo) == 64 && alignof(BvhInfo) == 4);

/// BvhInfo::flags bits.
enum BvhInfoFlags : uint32_t {
    kBvhInfoHasEpo = 1u << 0, ///< epo_cost was computed
};

/// TraceNode::child bit: the child is a leaf; the low 31 bits are its first primitive.
inline constexpr uint32_t kTraceLeafBit = 0x80000000u;
inline constexpr uint32_t kTraceIndexMask = 0x7fffffffu;

/// A 64-byte binary BVH node in the GPU trace layout (section TraceBvhNodes), after Aila and Laine,
/// "Understanding the Efficiency of Ray Traversal on GPUs", HPG 2009: a node holds the boxes of
/// both its children, so one node fetch (four 16-byte loads) decides which children a ray enters.
/// The compiler emits it from BvhNodes: one TraceNode per interior BvhNode, in the same depth-first
/// order (node 0 the root, every child index above its parent's). Child i is interior when
/// `child[i]` lacks kTraceLeafBit (then it indexes TraceBvhNodes and count[i] is 0), else a leaf of
/// primitives [child[i] & kTraceIndexMask, + (count[i] & kLeafCountMask)) of TrianglePositions, or of
/// AnalyticPrimitives when count[i] has kLeafAnalyticBit, of Instances when it has kLeafInstanceBit:
/// exactly the BvhNodes leaves. With instancing the world tree's nodes come first, then each Blas's
/// (Blas::trace_root), every child index absolute. When the
/// whole tree is one leaf, node 0 holds it in child 0 and child 1 is empty: a leaf of no primitives
/// whose box is (+inf, -inf), which no ray enters.
struct TraceNode {
    float child_min[2][3];
    float child_max[2][3];
    uint32_t child[2]; ///< interior child node index, or kTraceLeafBit | first primitive
    uint32_t count[2]; ///< 0 for interior children, else primitive count | kLeafAnalyticBit

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const TraceNode&, const TraceNode&) = default;
};
static_assert(sizeof(TraceNode) == 64 && alignof(TraceNode) == 4);
static_assert(offsetof(TraceNode, child) == 48);

/// Children per WideBvhNode.
inline constexpr uint32_t kWideBvhWidth = 8;
/// WideBvhNode::primitive_base bit: the node's leaf children index AnalyticPrimitives, not
/// TrianglePositions (the mask gives the index).
inline constexpr uint32_t kWideLeafAnalyticBit = 0x80000000u;
/// WideBvhNode::primitive_base bit: the node's leaf children index Instances (minor 5).
inline constexpr uint32_t kWideLeafInstanceBit = 0x40000000u;
inline constexpr uint32_t kWidePrimitiveBaseMask = 0x3fffffffu;
/// Most primitives one wide leaf child may hold (3 bits of WideBvhNode::meta).
inline constexpr uint32_t kWideMaxLeafPrimitives = 7;
/// The leaf children of one wide node lie in [primitive_base, primitive_base + this).
inline constexpr uint32_t kWidePrimitiveWindow = 32;

/// An 8-wide compressed BVH node (section WideBvhNodes), after Ylitie, Karras and Laine,
/// "Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs", HPG 2017. Child slot
/// i's box along axis k decodes as origin[k] + q * 2^exponent[k] for q = q_lo_*[i] (min) and
/// q_hi_*[i] (max); the compiler rounds outward so the decoded box holds the child's exact box.
/// Slot i is empty when meta[i] == 0, interior when imask bit i is set (meta[i] = 0x20 | (24 + i)),
/// else a leaf: primitives [base + (meta[i] & 31), base + (meta[i] & 31) + (meta[i] >> 5)) with
/// base = primitive_base & kWidePrimitiveBaseMask, of AnalyticPrimitives when primitive_base has
/// kWideLeafAnalyticBit, of Instances when it has kWideLeafInstanceBit, else of TrianglePositions.
/// With instancing the world tree's nodes come first, then each Blas's (Blas::wide_root). The interior children of a node are stored
/// contiguously from child_base in slot order: slot i's node is child_base + popcount(imask & ((1 << i) - 1)).
/// Node 0 is the root. Children are placed in slots by direction (slot i holds the child farthest
/// towards the octant whose axis k is negative when bit k of i is clear), so a traversal visiting
/// slots in the order j ^ octant(ray) goes roughly front to back. Leaves are exactly the binary
/// tree's leaves (same primitive ranges), so both trees index the same primitive arrays.
struct WideBvhNode {
    float origin[3];        ///< quantization origin p (the node box's min corner)
    int8_t exponent[3];     ///< per-axis scale 2^e, e in [-126, 127]
    uint8_t imask;          ///< bit i: slot i is an interior child
    uint32_t child_base;    ///< index of the first interior child
    uint32_t primitive_base; ///< first primitive of the leaf children | kWideLeafAnalyticBit
    uint8_t meta[8];        ///< per-slot: 0 empty; interior 0x20 | (24 + i); leaf (count << 5) | offset
    uint8_t q_lo_x[8];
    uint8_t q_lo_y[8];
    uint8_t q_lo_z[8];
    uint8_t q_hi_x[8];
    uint8_t q_hi_y[8];
    uint8_t q_hi_z[8];

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const WideBvhNode&, const WideBvhNode&) = default;
};
static_assert(sizeof(WideBvhNode) == 80 && alignof(WideBvhNode) == 4);
static_assert(offsetof(WideBvhNode, meta) == 24 && offsetof(WideBvhNode, q_lo_x) == 32);

/// Instance::flags bits.
enum InstanceFlags : uint32_t {
    /// det(world_from_object) < 0: the placement mirrors the mesh, so its triangles' winding (and
    /// with it the geometric normal of p0, p1, p2) is reversed in world space; shading flips it back.
    kInstanceMirrored = 1u << 0,
};

/// One placement of a bottom-level mesh (section Instances, minor 5), in world-tree leaf order.
/// Matrices as AnalyticPrimitive's: 3x4 row-major affine, p_world = M[0..2][0..2] p_object + M[.][3];
/// `object_from_world` is its inverse. A ray enters the mesh as (object_from_world o,
/// object_from_world d) with d not renormalised, so hit distances t are the same in both spaces.
struct Instance {
    float world_from_object[12];
    float object_from_world[12];
    float bounds_min[3];   ///< world bounds: the Blas box's eight corners transformed
    uint32_t blas;         ///< index into Blas
    float bounds_max[3];
    uint32_t flags;        ///< InstanceFlags
    uint32_t material;     ///< material of every triangle of this placement, or kNone: the triangles' own
    uint32_t object;       ///< index into Objects
    uint32_t reserved[2];  ///< 0

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const Instance&, const Instance&) = default;
};
static_assert(sizeof(Instance) == 144 && alignof(Instance) == 4);

/// One bottom-level acceleration structure (section Blas, minor 5): a unique mesh with its own
/// tree over its own object-space triangles. Its triangles are the contiguous range
/// [first_triangle, first_triangle + triangle_count) of TrianglePositions (and every array parallel
/// to it), after the world triangles and the ranges of the Blas entries before it. Its trees lie in
/// BvhNodes [node_root, node_root + node_count) (node_root even, node_root + 1 padding), in
/// TraceBvhNodes [trace_root, trace_root + trace_node_count) and, when the file has WideBvhNodes, in
/// WideBvhNodes [wide_root, wide_root + wide_node_count) (else wide_root is kNone and the count 0),
/// in Blas order after the world tree's nodes; indices inside them are absolute. Leaves hold only
/// its triangles.
struct Blas {
    float bounds_min[3];       ///< object-space bounds of its triangles
    uint32_t node_root;        ///< BvhNodes index of its root
    float bounds_max[3];
    uint32_t node_count;       ///< BvhNodes of its tree, the padding node included
    uint32_t first_triangle;
    uint32_t triangle_count;   ///< >= 1
    uint32_t trace_root;       ///< TraceBvhNodes index of its root
    uint32_t trace_node_count;
    uint32_t wide_root;        ///< WideBvhNodes index of its root, or kNone
    uint32_t wide_node_count;
    uint32_t depth;            ///< levels below its root of its deepest leaf (<= BvhInfo::depth)
    uint32_t name;             ///< string id (the mesh's source), or kNone

    /// Field-by-field equality (round-trip tests).
    friend bool operator==(const Blas&, const Blas&) = default;
};
static_assert(sizeof(Blas) == 64 && alignof(Blas) == 4);

/// Object kinds as written in the scene.
enum class ObjectKind : uint32_t {
    Sphere = 0,
    Box = 1,
    Mesh = 2, ///< glTF / OBJ / PLY
};

/// One scene object, for diagnostics.
struct ObjectInfo {
    uint32_t kind;          ///< ObjectKind
    uint32_t name;          ///< string id (e.g. "Objects/3" or a glTF node name)
    uint32_t source_file;   ///< string id of the mesh file, kNone for analytic shapes
    uint32_t material;      ///< material index, kNone when per-triangle (meshes)
    uint32_t triangle_count;
    uint32_t dropped_triangles; ///< degenerate triangles removed at compile time
    uint32_t reserved[2];

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const ObjectInfo&, const ObjectInfo&) = default;
};
static_assert(sizeof(ObjectInfo) == 32 && alignof(ObjectInfo) == 4);

/// Light::kind values (the low 8 bits of Light::kind).
enum class LightKind : uint32_t {
    Triangle = 0, ///< index into TrianglePositions (a world-space triangle)
    Analytic = 1, ///< index into AnalyticPrimitives
    /// index into TrianglePositions: an object-space triangle of a Blas, placed by the instance in
    /// bits 8-31 of Light::kind (minor 5). Each placement of an emissive mesh is its own light.
    InstanceTriangle = 2,
};
inline constexpr uint32_t kLightKindMask = 0xffu;
inline constexpr uint32_t kLightInstanceShift = 8;
/// Instances a light can name (24 bits of Light::kind).
inline constexpr uint32_t kMaxLightInstances = 1u << 24;

/// Light::kind of an emissive triangle of instance `instance`.
constexpr uint32_t instance_light_kind(uint32_t instance) {
    return static_cast<uint32_t>(LightKind::InstanceTriangle) | (instance << kLightInstanceShift);
}

/// One emissive primitive.
struct Light {
    /// LightKind in bits 0-7; for InstanceTriangle the instance in bits 8-31 (0 otherwise). Lights
    /// sort by this whole word, then by `index`.
    uint32_t kind;
    uint32_t index;  ///< primitive index
    float power;     ///< emitted power (luminance of emission * area * pi), for sampling
    float area;      ///< world-space surface area

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const Light&, const Light&) = default;
};
static_assert(sizeof(Light) == 16 && alignof(Light) == 4);

/// TextureInfo::format values: 4 bytes per texel, R G B A.
enum class TextureFormat : uint32_t {
    Rgba8Srgb = 0,   ///< colour (base colour, emission): RGB sRGB-encoded, A linear
    Rgba8Linear = 1, ///< data (metal-roughness, normal map): all channels linear
};
inline constexpr uint32_t kTextureFormatCount = 2;

/// TextureInfo::wrap_s / wrap_t values (the glTF sampler wrap modes).
enum class TextureWrap : uint32_t {
    Repeat = 0,
    MirroredRepeat = 1,
    ClampToEdge = 2,
};
inline constexpr uint32_t kTextureWrapCount = 3;

/// TextureInfo::flags bits.
enum TextureFlags : uint32_t {
    kTextureTransformed = 1u << 0, ///< uv_transform applies (KHR_texture_transform); else identity
};

/// Most mip levels one texture may store (a full chain of a 32768-texel edge).
inline constexpr uint32_t kMaxMipLevels = 16;
/// Every mip level starts at a multiple of this within TexturePixels.
inline constexpr uint64_t kMipAlignment = 16;

/// One texture: a mip chain in TexturePixels. Level l is max(1, width >> l) x max(1, height >> l)
/// texels, row-major from the top-left texel (the glTF uv origin), 4 bytes each, tightly packed.
struct TextureInfo {
    uint32_t width;       ///< level 0 width, >= 1
    uint32_t height;      ///< level 0 height, >= 1
    uint32_t mip_count;   ///< levels stored, [1, kMaxMipLevels]
    uint32_t format;      ///< TextureFormat
    uint32_t wrap_s;      ///< TextureWrap along u
    uint32_t wrap_t;      ///< TextureWrap along v
    uint32_t name;        ///< string id
    uint32_t source_file; ///< string id of the image file (or "<gltf>#images/N" when embedded)
    uint64_t mip_offsets[kMaxMipLevels]; ///< byte offset of each level in TexturePixels; unused = 0
    /// With kTextureTransformed: the lookup uses (u', v') = M (u, v, 1), M 2x3 row-major
    /// (KHR_texture_transform's translation * rotation * scale). Minor 2.
    float uv_transform[6];
    uint32_t flags;       ///< TextureFlags (minor 2)
    uint32_t reserved;    ///< 0

    /// Field-by-field equality (round-trip tests).
    friend bool operator==(const TextureInfo&, const TextureInfo&) = default;
};
static_assert(sizeof(TextureInfo) == 192 && alignof(TextureInfo) == 8);
static_assert(offsetof(TextureInfo, mip_offsets) == 32);

/// Per-vertex tangents of one triangle, parallel to TriangleAttributes (section TriangleTangents,
/// present when a normal-mapped material needs them). xyz: unit world-space tangent along +u;
/// w: bitangent sign, bitangent = w * cross(normal, tangent) (the glTF TANGENT convention). An
/// all-zero row means "no tangent frame": the normal map is not applied to that triangle.
struct TriangleTangents {
    float t0[4];
    float t1[4];
    float t2[4];

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const TriangleTangents&, const TriangleTangents&) = default;
};
static_assert(sizeof(TriangleTangents) == 48 && alignof(TriangleTangents) == 4);

/// Per-vertex colours of one triangle (glTF COLOR_0, linear RGBA), parallel to TriangleAttributes
/// (section TriangleColors, present when any mesh has vertex colours; others get 1, 1, 1, 1).
struct TriangleColors {
    float c0[4];
    float c1[4];
    float c2[4];

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const TriangleColors&, const TriangleColors&) = default;
};
static_assert(sizeof(TriangleColors) == 48 && alignof(TriangleColors) == 4);

/// The second texture-coordinate set of one triangle (glTF TEXCOORD_1), parallel to
/// TriangleAttributes (section TriangleUvSet1, present when some material has a MaterialUvSetBits
/// bit set; triangles of meshes without a second set hold zeros). Same corner order as
/// TriangleAttributes::uv0..uv2. Minor 3.
struct TriangleUvSet1 {
    float uv0[2];
    float uv1[2];
    float uv2[2];

    /// Field-by-field equality (round-trip tests); floats compare with ==.
    friend bool operator==(const TriangleUvSet1&, const TriangleUvSet1&) = default;
};
static_assert(sizeof(TriangleUvSet1) == 24 && alignof(TriangleUvSet1) == 4);

/// EnvironmentMap::flags bits.
enum EnvironmentFlags : uint32_t {
    kEnvironmentDefault = 1u << 0, ///< the map the scene names: rendered unless the user picks another
};

/// One equirectangular environment map (minor 2). Direction d in the map's frame has
/// theta = acos(d.y) (row axis, 0 = top row = +y) and phi = atan2(d.z, d.x) in [0, 2 pi) (column
/// axis); a world direction w maps to d = transpose(world_from_env) w. Every offset is a byte
/// offset into EnvironmentData, a multiple of kMipAlignment. Mip level l holds
/// max(1, width >> l) x max(1, height >> l) RGB float texels (12 bytes each), row-major from the
/// top-left texel. The importance-sampling tables cover level 0: `marginal_offset` holds height + 1
/// floats (the CDF over rows of the row sums of luminance * sin(theta)), `conditional_offset`
/// height rows of width + 1 floats (the CDF over columns within each row). Every CDF starts at 0,
/// is non-decreasing and ends at exactly 1.
struct EnvironmentMap {
    uint32_t width;          ///< level 0 texels along phi, >= 1
    uint32_t height;         ///< level 0 texels along theta, >= 1
    uint32_t mip_count;      ///< levels stored, [1, kMaxMipLevels]
    uint32_t flags;          ///< EnvironmentFlags
    uint32_t name;           ///< string id (the file's base name)
    uint32_t source_file;    ///< string id of the image file
    float intensity;         ///< radiance scale (INTENSITY), >= 0
    float select_probability; ///< odds that next-event estimation samples this map instead of a light, [0, 1]
    float world_from_env[9]; ///< rotation (ROTATION), 3x3 row-major, orthonormal
    float luminance_integral; ///< integral of luminance * intensity over the sphere (W sr^-1 m^-2 sr)
    uint64_t marginal_offset;    ///< height + 1 floats
    uint64_t conditional_offset; ///< height * (width + 1) floats
    uint64_t mip_offsets[kMaxMipLevels]; ///< byte offset of each level; unused = 0
    uint32_t reserved[6];    ///< 0

    /// Field-by-field equality (round-trip tests).
    friend bool operator==(const EnvironmentMap&, const EnvironmentMap&) = default;
};
static_assert(sizeof(EnvironmentMap) == 240 && alignof(EnvironmentMap) == 8);
static_assert(offsetof(EnvironmentMap, marginal_offset) == 72);

/// One entry of the light-selection alias table (LightSampling, parallel to Lights; minor 2),
/// built with Vose's method (Vose, "A Linear Algorithm for Generating Random Numbers with a Given
/// Distribution", IEEE TSE 1991): column i keeps light i with probability `threshold`, otherwise it
/// picks `alias`. `pmf` is the probability of light i (power-proportional), for MIS weights.
struct LightAlias {
    float threshold; ///< [0, 1]
    uint32_t alias;  ///< index into Lights
    float pmf;       ///< selection probability of light i, [0, 1]; the pmfs sum to 1
    uint32_t reserved; ///< 0

    /// Field-by-field equality (round-trip tests).
    friend bool operator==(const LightAlias&, const LightAlias&) = default;
};
static_assert(sizeof(LightAlias) == 16 && alignof(LightAlias) == 4);

/// Width or height of mip level `level` of a `size`-texel edge: max(1, size >> level).
constexpr uint32_t mip_extent(uint32_t size, uint32_t level) {
    return level >= 32 || (size >> level) == 0 ? 1u : size >> level;
}

} // namespace kiln::format
