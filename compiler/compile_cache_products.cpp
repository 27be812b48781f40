#include "compiler/compile_cache_products.h"

#include "compiler/image_decode.h"
#include "compiler/instancing.h"
#include "compiler/mesh_builder.h"
#include "compiler/texture_mips.h"

#include <algorithm>
#include <cstring>
#include <filesystem>

namespace kiln::compiler {

void add_bvh_config(CacheKeyBuilder& k, const BvhBuildConfig& c) {
    k.value(c.builder).value(c.bin_count).value(c.max_leaf_size).value(c.traversal_cost).value(c.intersection_cost);
    k.value(c.sbvh_alpha).value(c.sbvh_max_duplication);
}

void add_mesh_rows_key(CacheKeyBuilder& k, const MeshSourceIR& source, uint64_t source_hash) {
    k.value(source_hash).value(uint64_t{source.parts.size()});
    for (const MeshPartIR& part : source.parts) {
        k.value(part.material);
        k.array(std::span<const uint32_t>(part.data->materials));
    }
}

namespace {

/// The world bounds of each primitive, all the builder reads of analytics and instances.
template <class T> std::vector<float> world_bounds(std::span<const T> prims) {
    std::vector<float> out;
    out.reserve(prims.size() * 6);
    for (const T& p : prims) {
        out.insert(out.end(), p.bounds_min, p.bounds_min + 3);
        out.insert(out.end(), p.bounds_max, p.bounds_max + 3);
    }
    return out;
}

std::vector<uint8_t> tree_payload(const BvhBuildResult& t) {
    PayloadWriter w;
    w.value(t.info);
    w.array(t.nodes);
    w.array(t.triangle_order);
    w.array(t.analytic_order);
    w.array(t.instance_order);
    return w.bytes();
}

bool parse_tree(std::span<const uint8_t> payload, BvhBuildResult& t) {
    PayloadReader r(payload);
    return r.value(t.info) && r.array(t.nodes) && r.array(t.triangle_order) && r.array(t.analytic_order) &&
           r.array(t.instance_order) && !t.nodes.empty() && r.done();
}

/// The cached tree under `key`, or false (a payload of the wrong shape is rejected).
bool load_tree(CompileCache& cache, CacheKind kind, const CacheKey& key, BvhBuildResult& out) {
    CachedPayload payload;
    if (!cache.load(kind, key, payload)) return false;
    if (parse_tree(payload, out)) return true;
    out = BvhBuildResult{};
    cache.reject(kind, key, "not a BVH tree of the expected layout");
    return false;
}

/// The product under `key`: read back by `parse` (true when the payload is well formed) when the
/// cache holds it, else made by `build` and stored as `write` lays it out. A malformed entry is
/// rejected with a warning naming `what` and rebuilt; `parse` leaves its output as it found it or
/// in any state `build` overwrites. `payload` holds the mapped entry on a hit, for a product that
/// keeps views into it, read as `read` says.
template <class Parse, class Build, class Write>
Status load_or_build(CompileCache& cache, CacheKind kind, const CacheKey& key, const char* what, Parse parse,
                     Build build, Write write, CachedPayload& payload,
                     CompileCache::Read read = CompileCache::Read::Mapped) {
    if (cache.load(kind, key, payload, read)) {
        if (parse(std::span<const uint8_t>(payload))) return Status::success();
        cache.reject(kind, key, std::string("not ") + what + " of the expected layout");
    }
    payload.reset();
    KILN_TRY(build());
    PayloadWriter w;
    write(w);
    cache.store(kind, key, w.bytes());
    return Status::success();
}

/// load_or_build for a product that copies what it needs out of the payload.
template <class Parse, class Build, class Write>
Status load_or_build(CompileCache& cache, CacheKind kind, const CacheKey& key, const char* what, Parse parse,
                     Build build, Write write) {
    CachedPayload payload;
    return load_or_build(cache, kind, key, what, parse, build, write, payload);
}

CacheKey blas_key(const MeshIR& mesh, const BvhBuildConfig& config) {
    CacheKeyBuilder k(CacheKind::BlasTree);
    add_bvh_config(k, config);
    k.array(std::span<const format::TrianglePositions>(mesh.triangles.positions));
    return k.key();
}

std::vector<uint8_t> layouts_payload(const TreeLayouts& l) {
    PayloadWriter w;
    w.array(l.trace);
    w.array(l.wide.nodes);
    w.value(l.wide.sah_cost);
    w.value(l.wide.wrapper_nodes);
    w.value(l.wide.leaves);
    w.value(l.wide.depth);
    w.array(std::span<const char>(l.wide_error.data(), l.wide_error.size()));
    return w.bytes();
}

bool parse_layouts(std::span<const uint8_t> payload, TreeLayouts& l) {
    PayloadReader r(payload);
    std::vector<char> error;
    const bool ok = r.array(l.trace) && r.array(l.wide.nodes) && r.value(l.wide.sah_cost) &&
                    r.value(l.wide.wrapper_nodes) && r.value(l.wide.leaves) && r.value(l.wide.depth) && r.array(error) &&
                    r.done();
    l.wide_error.assign(error.begin(), error.end());
    return ok;
}

TreeLayouts one_tree_layouts(CompileCache& cache, const BvhBuildResult& tree, const WideBvhConfig& config, bool wide) {
    if (tree.nodes.size() < kCachedLayoutMinNodes) return tree_layouts(tree, config, wide);
    CacheKeyBuilder k(CacheKind::TreeLayouts);
    k.value(config.collapse).value(config.traversal_cost).value(config.intersection_cost).value(wide);
    k.array(std::span<const format::BvhNode>(tree.nodes));
    const CacheKey key = k.key();
    CachedPayload payload;
    TreeLayouts out;
    if (cache.load(CacheKind::TreeLayouts, key, payload)) {
        if (parse_layouts(payload, out)) return out;
        cache.reject(CacheKind::TreeLayouts, key, "not traversal layouts of the expected layout");
    }
    out = tree_layouts(tree, config, wide);
    cache.store(CacheKind::TreeLayouts, key, layouts_payload(out));
    return out;
}

} // namespace

Status cached_tree_layouts(CompileCache* cache, const BvhBuildResult& world, const std::vector<BvhBuildResult>& blas_trees,
                           const WideBvhConfig& config, bool wide, std::vector<TreeLayouts>& out) {
    out.clear();
    if (cache == nullptr) {
        out.push_back(tree_layouts(world, config, wide));
        for (const BvhBuildResult& t : blas_trees) out.push_back(tree_layouts(t, config, wide));
        return Status::success();
    }
    out.push_back(one_tree_layouts(*cache, world, config, wide));
    for (const BvhBuildResult& t : blas_trees) // no tree: a mesh whose blas-sections entry has them
        out.push_back(t.nodes.empty() ? TreeLayouts{} : one_tree_layouts(*cache, t, config, wide));
    return Status::success();
}

Status cached_build_bvh(CompileCache* cache, std::span<const format::TrianglePositions> triangles,
                        std::span<const format::AnalyticPrimitive> analytics,
                        std::span<const format::Instance> instances, const BvhBuildConfig& config, BvhBuildResult& out) {
    if (cache == nullptr) return build_bvh(triangles, analytics, instances, config, out);
    CacheKeyBuilder k(CacheKind::WorldTree);
    add_bvh_config(k, config);
    k.array(triangles);
    k.array(std::span<const float>(world_bounds(analytics)));
    k.array(std::span<const float>(world_bounds(instances)));
    const CacheKey key = k.key();
    if (load_tree(*cache, CacheKind::WorldTree, key, out)) return Status::success();
    KILN_TRY(build_bvh(triangles, analytics, instances, config, out));
    cache->store(CacheKind::WorldTree, key, tree_payload(out));
    return Status::success();
}

Status cached_build_blas_trees(CompileCache* cache, const SceneIR& scene, const BvhBuildConfig& config,
                               std::vector<BvhBuildResult>& trees) {
    if (cache == nullptr) return build_blas_trees(scene, config, trees);
    const size_t n = scene.meshes.size();
    trees.assign(n, BvhBuildResult{});
    std::vector<CacheKey> keys(n);
    std::vector<uint8_t> have(n, 0);
    std::vector<uint8_t> built(n, 0);
    for (size_t i = 0; i < n; ++i) {
        if (scene.meshes[i].sections != nullptr) { // the emit needs no tree: its entry has the nodes
            have[i] = 1;
            continue;
        }
        keys[i] = blas_key(scene.meshes[i], config);
        have[i] = load_tree(*cache, CacheKind::BlasTree, keys[i], trees[i]) ? 1 : 0;
        built[i] = 1 - have[i];
    }
    KILN_TRY(build_blas_trees(scene, config, trees, &have));
    for (size_t i = 0; i < n; ++i)
        if (built[i] != 0) cache->store(CacheKind::BlasTree, keys[i], tree_payload(trees[i]));
    return Status::success();
}

namespace {

/// An optional row array holds no rows or one per triangle.
template <class T> bool optional_rows(const std::vector<T>& rows, size_t triangles) {
    return rows.empty() || rows.size() == triangles;
}

bool parse_mesh_triangles(std::span<const uint8_t> payload, TriangleArrays& t, uint32_t& dropped) {
    PayloadReader r(payload);
    return r.value(dropped) && r.array(t.positions) && r.array(t.attributes) && r.array(t.tangents) &&
           r.array(t.colors) && r.array(t.uv1) && r.done() && t.attributes.size() == t.positions.size() &&
           optional_rows(t.tangents, t.positions.size()) && optional_rows(t.colors, t.positions.size()) &&
           optional_rows(t.uv1, t.positions.size());
}

} // namespace

Status cached_object_space_triangles(CompileCache* cache, const MeshSourceIR& source, uint64_t source_hash,
                                     TriangleArrays& out, uint32_t& dropped) {
    if (cache == nullptr) {
        dropped = object_space_triangles(source, out);
        return Status::success();
    }
    CacheKeyBuilder k(CacheKind::MeshTriangles);
    add_mesh_rows_key(k, source, source_hash);
    return load_or_build(
        *cache, CacheKind::MeshTriangles, k.key(), "mesh triangles",
        [&](std::span<const uint8_t> payload) { return parse_mesh_triangles(payload, out, dropped); },
        [&] {
            out = TriangleArrays{};
            dropped = object_space_triangles(source, out);
            return Status::success();
        },
        [&](PayloadWriter& w) {
            w.value(dropped);
            w.array(out.positions);
            w.array(out.attributes);
            w.array(out.tangents);
            w.array(out.colors);
            w.array(out.uv1);
        });
}

namespace {

/// The parsed arrays read back: indices whole triangles naming existing vertices, normals and uvs
/// one per vertex or none (what parse_ply guarantees; checked again, an entry is file input).
bool parse_ply_entry(std::span<const uint8_t> payload, MeshData& md, uint32_t& small_polygons) {
    PayloadReader r(payload);
    if (!(r.value(small_polygons) && r.array(md.positions) && r.array(md.normals) && r.array(md.uvs) &&
          r.array(md.indices) && r.done()))
        return false;
    const size_t vertices = md.positions.size();
    return md.indices.size() % 3 == 0 && optional_rows(md.normals, vertices) && optional_rows(md.uvs, vertices) &&
           std::all_of(md.indices.begin(), md.indices.end(), [&](uint32_t i) { return i < vertices; });
}

} // namespace

Status cached_parse_ply(CompileCache* cache, const std::string& path, MeshData& out, uint32_t& small_polygons) {
    FileIdentity identity;
    if (cache == nullptr || !stable_file_identity(path, identity)) return parse_ply(path, out, small_polygons);
    CacheKeyBuilder k(CacheKind::MeshFile);
    k.text(path).value(identity);
    return load_or_build(
        *cache, CacheKind::MeshFile, k.key(), "a parsed PLY mesh",
        [&](std::span<const uint8_t> payload) { return parse_ply_entry(payload, out, small_polygons); },
        [&] {
            out = MeshData{};
            return parse_ply(path, out, small_polygons);
        },
        [&](PayloadWriter& w) {
            w.value(small_polygons);
            w.array(out.positions);
            w.array(out.normals);
            w.array(out.uvs);
            w.array(out.indices);
        });
}

Status cached_decode_image(CompileCache* cache, std::span<const uint8_t> encoded, const std::string& name_hint,
                           const std::string& where, DecodedImage& out) {
    if (cache == nullptr) return decode_image(encoded, name_hint, where, out);
    CacheKeyBuilder k(CacheKind::TextureImage);
    k.value(uint64_t{kMaxTextureTexels}).value(image_decoder_id());
    k.array(encoded);
    // A hit keeps the entry mapped and the image a view into it (DecodedImage::view): level 0 is
    // then written into the .kiln straight from the entry (cached_mip_chain, emit).
    auto mapped = std::make_shared<CachedPayload>();
    KILN_TRY(load_or_build(
        *cache, CacheKind::TextureImage, k.key(), "a decoded image",
        [&](std::span<const uint8_t> payload) {
            PayloadReader r(payload);
            std::span<const uint8_t> view;
            if (!(r.value(out.width) && r.value(out.height) && r.value(out.pixels_hash) && r.bytes_view(view) &&
                  r.done() && view.size() == uint64_t{out.width} * out.height * 4u))
                return false;
            out.view = mapped->piece(view);
            out.has_pixels_hash = true; // the payload's own hash vouches for it
            return true;
        },
        [&] {
            out = DecodedImage{};
            return decode_image(encoded, name_hint, where, out);
        },
        [&](PayloadWriter& w) {
            out.pixels_hash = content_hash(out.rgba.data(), out.rgba.size());
            out.has_pixels_hash = true;
            w.value(out.width);
            w.value(out.height);
            w.value(out.pixels_hash);
            w.array(out.rgba);
        },
        *mapped, CompileCache::Read::Streamed)); // the pixels go to the output from the entry file
    if (out.view.bytes.data() != nullptr) out.backing = std::move(mapped);
    return Status::success();
}

namespace {

/// Zeros for the padding between level 0 and level 1 (less than kMipAlignment bytes).
constexpr uint8_t kMipPadding[format::kMipAlignment] = {};

/// The chain of a mip entry's hit: level 0, its padding and `below` as pieces when level 0 is a
/// mapped cache entry too (nothing copied), else copied into out.pixels.
void assemble_chain(const DecodedImage& image, uint64_t level1, std::span<const uint8_t> below,
                    const std::shared_ptr<const CachedPayload>& mips, TextureIR& out) {
    const std::span<const uint8_t> rgba8 = image.pixels();
    const std::span<const uint8_t> padding(kMipPadding, static_cast<size_t>(level1 - rgba8.size()));
    if (image.backing != nullptr) {
        out.pieces = {image.pixels_piece(), padding, mips->piece(below)};
        out.backing = {image.backing, mips};
        return;
    }
    out.pixels.reserve(static_cast<size_t>(level1 + below.size()));
    out.pixels.assign(rgba8.begin(), rgba8.end());
    out.pixels.insert(out.pixels.end(), padding.begin(), padding.end());
    out.pixels.insert(out.pixels.end(), below.begin(), below.end());
}

} // namespace

Status cached_mip_chain(CompileCache* cache, const DecodedImage& image, uint64_t rgba8_hash,
                        format::TextureFormat texture_format, TextureIR& out) {
    const std::span<const uint8_t> rgba8 = image.pixels();
    const uint32_t width = image.width, height = image.height;
    if (cache == nullptr) return build_mip_chain(rgba8, width, height, texture_format, out);
    CacheKeyBuilder k(CacheKind::TextureMips);
    k.value(width).value(height).value(texture_format);
    k.hashed_bytes(rgba8.size(), rgba8_hash); // the same key as k.array(rgba8)
    // The entry holds the levels below 0 only: level 0 is the input.
    auto mapped = std::make_shared<CachedPayload>();
    return load_or_build(
        *cache, CacheKind::TextureMips, k.key(), "a mip chain",
        [&](std::span<const uint8_t> payload) {
            PayloadReader r(payload);
            format::TextureInfo info{};
            uint64_t total = 0, level1 = 0;
            std::span<const uint8_t> below;
            if (!(r.value(info) && r.value(total) && r.value(level1) && r.bytes_view(below) && r.done() &&
                  level1 >= rgba8.size() && level1 - rgba8.size() < format::kMipAlignment &&
                  level1 + below.size() == total))
                return false;
            out.info = info;
            assemble_chain(image, level1, below, mapped, out);
            return true;
        },
        [&] {
            out.pieces.clear();
            out.backing.clear();
            out.pixels.clear();
            return build_mip_chain(rgba8, width, height, texture_format, out);
        },
        [&](PayloadWriter& w) {
            const uint64_t level1 = out.info.mip_count > 1 ? out.info.mip_offsets[1] : out.pixels.size();
            w.value(out.info);
            w.value(uint64_t{out.pixels.size()});
            w.value(level1);
            w.array(std::span<const uint8_t>(out.pixels).subspan(static_cast<size_t>(level1)));
        },
        *mapped, CompileCache::Read::Streamed); // written to the output from the entry file
}

Status cached_environment_image(CompileCache* cache, const std::string& path, EnvironmentIR& out,
                                std::vector<std::string>* warnings) {
    std::vector<uint8_t> file;
    if (cache == nullptr || !read_whole_file(path, file)) return load_environment_image(path, out, warnings);
    // The path is in the key because the entry keeps the warnings, which name it.
    CacheKeyBuilder k(CacheKind::EnvironmentImage);
    k.value(image_decoder_id());
    k.text(path);
    k.array(std::span<const uint8_t>(file));
    std::vector<std::string> own; // this image's warnings: kept in the entry, given on every compile
    KILN_TRY(load_or_build(
        *cache, CacheKind::EnvironmentImage, k.key(), "an environment image",
        [&](std::span<const uint8_t> payload) {
            PayloadReader r(payload);
            uint64_t warning_count = 0;
            bool ok = r.value(out.width) && r.value(out.height) && r.array(out.texels) && r.value(warning_count) &&
                      warning_count < 16;
            for (uint64_t i = 0; ok && i < warning_count; ++i) {
                std::vector<char> text;
                ok = r.array(text);
                own.emplace_back(text.begin(), text.end());
            }
            if (!(ok && r.done() && out.texels.size() == uint64_t{out.width} * out.height * 3u)) {
                own.clear();
                return false;
            }
            out.name = std::filesystem::path(path).stem().string();
            out.source_file = path;
            return true;
        },
        [&] { return load_environment_image(path, out, &own); },
        [&](PayloadWriter& w) {
            w.value(out.width);
            w.value(out.height);
            w.array(out.texels);
            w.value(uint64_t{own.size()});
            for (const std::string& s : own) w.array(std::span<const char>(s.data(), s.size()));
        }));
    if (warnings != nullptr) warnings->insert(warnings->end(), own.begin(), own.end());
    return Status::success();
}

Status cached_bake_environment(CompileCache* cache, const EnvironmentIR& env, BakedEnvironment& out) {
    if (cache == nullptr) return bake_environment(env, out);
    CacheKeyBuilder k(CacheKind::EnvironmentTables);
    k.value(env.width).value(env.height).value(env.intensity).value(env.world_from_env).value(env.scene_default);
    k.array(std::span<const float>(env.texels));
    return load_or_build(
        *cache, CacheKind::EnvironmentTables, k.key(), "environment tables",
        [&](std::span<const uint8_t> payload) {
            PayloadReader r(payload);
            return r.value(out.map) && r.array(out.bytes) && r.done();
        },
        [&] {
            out = BakedEnvironment{};
            return bake_environment(env, out);
        },
        [&](PayloadWriter& w) {
            w.value(out.map);
            w.array(out.bytes);
        });
}

} // namespace kiln::compiler
