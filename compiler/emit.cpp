#include "compiler/emit.h"

#include "compiler/bvh_trace_layout.h"
#include "compiler/compile_cache_products.h"
#include "compiler/bvh_wide.h"
#include "compiler/emit_instances.h"
#include "compiler/environment_import.h"
#include "compiler/light_tables.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace kiln::compiler {

namespace {

using Vec = std::array<float, 3>;

Vec column(const float* m, int c) { return {m[c], m[4 + c], m[8 + c]}; }

Vec cross(const Vec& a, const Vec& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

float norm(const Vec& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

float luminance(const float* c) { return 0.2126f * c[0] + 0.7152f * c[1] + 0.0722f * c[2]; }

float triangle_area(const format::TrianglePositions& t) {
    const Vec e1{t.p1[0] - t.p0[0], t.p1[1] - t.p0[1], t.p1[2] - t.p0[2]};
    const Vec e2{t.p2[0] - t.p0[0], t.p2[1] - t.p0[1], t.p2[2] - t.p0[2]};
    return 0.5f * norm(cross(e1, e2));
}

/// Mean linear value of an emission texture (its 1x1 mip level, the area average of level 0),
/// luminance-weighted; 1 when the material has none.
float emission_texture_scale(const SceneIR& scene, const format::Material& m) {
    if (m.emission_texture == format::kNone || m.emission_texture >= scene.textures.size()) return 1.0f;
    const TextureIR& t = scene.textures[m.emission_texture];
    const uint32_t last = t.info.mip_count == 0 ? 0 : t.info.mip_count - 1;
    const uint64_t offset = t.info.mip_offsets[last];
    if (offset + 4 > t.chain_size()) return 1.0f;
    float rgb[3];
    for (int c = 0; c < 3; ++c) {
        const float v = t.byte_at(offset + static_cast<uint64_t>(c)) / 255.0f;
        rgb[c] = t.info.format == static_cast<uint32_t>(format::TextureFormat::Rgba8Srgb)
                     ? (v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f))
                     : v;
    }
    return luminance(rgb);
}

bool emissive(const format::Material& m) {
    return m.emission[0] > 0.0f || m.emission[1] > 0.0f || m.emission[2] > 0.0f;
}

/// Reorders `a` in place by `order` (afterwards a[i] is the old a[order[i]]), following each cycle
/// of the permutation once: no second copy of the array.
template <class T> void reorder_in_place(std::vector<T>& a, const std::vector<uint32_t>& order) {
    std::vector<bool> done(a.size(), false);
    for (size_t start = 0; start < a.size(); ++start) {
        if (done[start]) continue;
        T first = a[start];
        size_t j = start;
        for (;;) {
            done[j] = true;
            const size_t k = order[j];
            if (k == start) {
                a[j] = first;
                break;
            }
            a[j] = a[k];
            j = k;
        }
    }
}

/// a[i] = old a[order[i]] where `order` may repeat indices (SBVH copies): one gathered copy.
template <class T> void gather_copies(std::vector<T>& a, const std::vector<uint32_t>& order) {
    std::vector<T> out(order.size());
    for (size_t i = 0; i < order.size(); ++i) out[i] = a[order[i]];
    a.swap(out);
}

} // namespace

WideBvhConfig wide_bvh_config(const format::BvhInfo& info) {
    WideBvhConfig config;
    config.traversal_cost = info.traversal_cost;
    config.intersection_cost = info.intersection_cost;
    return config;
}

float analytic_area(const format::AnalyticPrimitive& prim) {
    const float* m = prim.world_from_object;
    const Vec x = column(m, 0), y = column(m, 1), z = column(m, 2);
    if (prim.type == static_cast<uint32_t>(format::AnalyticType::Box)) {
        // Unit cube: three pairs of unit faces, each mapped by the cross product of two columns.
        return 2.0f * (norm(cross(x, y)) + norm(cross(y, z)) + norm(cross(z, x)));
    }
    // Sphere of radius 0.5 mapped to an ellipsoid. For rotation * scale the semi-axes are half the
    // column lengths (columns stay orthogonal); Thomsen's formula with p = 1.6075.
    const float a = 0.5f * norm(x), b = 0.5f * norm(y), c = 0.5f * norm(z);
    if (std::fabs(a - b) < 1e-6f * a && std::fabs(b - c) < 1e-6f * a) return 4.0f * 3.14159265f * a * a;
    constexpr float p = 1.6075f;
    const float ap = std::pow(a, p), bp = std::pow(b, p), cp = std::pow(c, p);
    return 4.0f * 3.14159265f * std::pow((ap * bp + ap * cp + bp * cp) / 3.0f, 1.0f / p);
}

Status emit_sections(SceneIR& scene, const BvhBuildResult& bvh, const EmitOptions& options,
                     format::KilnWriter& writer, EmitSummary& summary) {
    using format::Compression;
    using format::SectionKind;
    const Compression cold = options.compress ? Compression::Zstd : Compression::None;
    // An SBVH order may name a triangle more than once (one copy per leaf), never skip one.
    const bool duplicated = bvh.triangle_order.size() != scene.triangle_positions.size();
    if (bvh.triangle_order.size() < scene.triangle_positions.size() ||
        bvh.analytic_order.size() != scene.analytics.size()) {
        return Status::error("internal error: BVH order does not cover the scene's primitives");
    }
    const size_t triangles = scene.triangle_positions.size();
    // TriangleUvSet1 is written when a material reads it; a scene whose triangles that read it were
    // all dropped still gets the (zero) rows the validator asks for.
    bool uses_uv1 = false;
    for (const MaterialIR& m : scene.materials) uses_uv1 |= m.material.uv_sets != 0u;
    if (uses_uv1 && scene.triangle_uv1.empty()) scene.triangle_uv1.resize(triangles, format::TriangleUvSet1{});
    if (!uses_uv1) scene.triangle_uv1.clear();
    if ((!scene.triangle_tangents.empty() && scene.triangle_tangents.size() != triangles) ||
        (!scene.triangle_colors.empty() && scene.triangle_colors.size() != triangles) ||
        (!scene.triangle_uv1.empty() && scene.triangle_uv1.size() != triangles)) {
        return Status::error("internal error: tangents, colours or second uvs not parallel to the triangles");
    }

    format::StringTableBuilder strings;
    format::SceneSettings settings = scene.settings;
    settings.output_name = strings.add(scene.output_name);
    settings.source_file = strings.add(scene.source_file);
    settings.generator = strings.add(std::string("kiln-compile ") + KILN_VERSION);

    std::vector<format::Material> materials;
    materials.reserve(scene.materials.size());
    for (const MaterialIR& m : scene.materials) {
        format::Material out = m.material;
        out.name = strings.add(m.name);
        materials.push_back(out);
    }

    // Textures: every mip chain in one TexturePixels blob, offsets rebased (each chain's size is a
    // multiple of kMipAlignment, so every level stays 16-byte aligned). The chains are written in
    // place as the section's pieces, not copied together: the scene outlives the write.
    std::vector<format::TextureInfo> textures;
    std::vector<format::SectionPiece> texture_pixels;
    uint64_t texture_bytes = 0;
    for (const TextureIR& t : scene.textures) {
        format::TextureInfo info = t.info;
        for (uint32_t l = 0; l < info.mip_count && l < format::kMaxMipLevels; ++l) info.mip_offsets[l] += texture_bytes;
        info.name = strings.add(t.name);
        info.source_file = t.source_file.empty() ? format::kNone : strings.add(t.source_file);
        for (const format::SectionPiece& piece : t.stored_pieces()) texture_pixels.push_back(piece);
        texture_bytes += t.chain_size();
        textures.push_back(info);
    }
    bool uses_textures = false;
    for (const format::Material& m : materials)
        uses_textures |= m.base_color_texture != format::kNone || m.metal_rough_texture != format::kNone ||
                         m.normal_texture != format::kNone || m.emission_texture != format::kNone;
    // Required when a material uses a texture: a reader that ignores them would render wrongly.
    const uint32_t texture_flags = uses_textures ? format::kSectionRequired : 0u;

    std::vector<format::ObjectInfo> objects;
    objects.reserve(scene.objects.size());
    for (const ObjectIR& o : scene.objects) {
        format::ObjectInfo out{};
        out.kind = static_cast<uint32_t>(o.kind);
        out.name = strings.add(o.name);
        out.source_file = o.source_file.empty() ? format::kNone : strings.add(o.source_file);
        out.material = o.material;
        out.triangle_count = o.triangle_count;
        out.dropped_triangles = o.dropped_triangles;
        objects.push_back(out);
    }

    // first_copy[i]: leaf-order triangle i is the first copy of its input triangle (lights and
    // counts take each real triangle once).
    std::vector<uint8_t> first_copy;
    if (duplicated) {
        std::vector<uint8_t> seen(scene.triangle_positions.size(), 0);
        first_copy.resize(bvh.triangle_order.size());
        for (size_t i = 0; i < bvh.triangle_order.size(); ++i) {
            const uint32_t t = bvh.triangle_order[i];
            if (t >= seen.size()) return Status::error("internal error: BVH order names a triangle out of range");
            first_copy[i] = seen[t] == 0 ? 1 : 0;
            seen[t] = 1;
        }
        gather_copies(scene.triangle_positions, bvh.triangle_order);
        gather_copies(scene.triangle_attributes, bvh.triangle_order);
        if (!scene.triangle_tangents.empty()) gather_copies(scene.triangle_tangents, bvh.triangle_order);
        if (!scene.triangle_colors.empty()) gather_copies(scene.triangle_colors, bvh.triangle_order);
        if (!scene.triangle_uv1.empty()) gather_copies(scene.triangle_uv1, bvh.triangle_order);
    } else {
        reorder_in_place(scene.triangle_positions, bvh.triangle_order);
        reorder_in_place(scene.triangle_attributes, bvh.triangle_order);
        if (!scene.triangle_tangents.empty()) reorder_in_place(scene.triangle_tangents, bvh.triangle_order);
        if (!scene.triangle_colors.empty()) reorder_in_place(scene.triangle_colors, bvh.triangle_order);
        if (!scene.triangle_uv1.empty()) reorder_in_place(scene.triangle_uv1, bvh.triangle_order);
    }
    reorder_in_place(scene.analytics, bvh.analytic_order);

    // Instancing: the Blas triangles after the world's, the instances in world-tree leaf order.
    const uint32_t world_triangles = static_cast<uint32_t>(scene.triangle_positions.size());
    const bool instanced = !scene.instances.empty();
    std::vector<format::Blas> blas;
    std::vector<uint8_t> blas_first_copy;
    std::vector<format::Instance> instances;
    if (instanced) {
        if (options.blas_trees == nullptr || options.blas_trees->size() != scene.meshes.size() ||
            bvh.instance_order.size() != scene.instances.size())
            return Status::error("internal error: instances without their Blas trees or world-tree order");
        append_blas_triangles(scene, *options.blas_trees, uses_uv1, blas, blas_first_copy);
        for (uint32_t i : bvh.instance_order) instances.push_back(scene.instances[i]);
        for (format::Blas& b : blas) summary.blas_triangles += b.triangle_count;
    }
    const std::vector<format::TrianglePositions>& positions = scene.triangle_positions;
    const std::vector<format::TriangleAttributes>& attributes = scene.triangle_attributes;
    const std::vector<format::AnalyticPrimitive>& analytics = scene.analytics;

    // Every emissive primitive, in leaf order, with its power for later importance sampling. An
    // emitter too large for float (fuzz finding 15: a cube of SCALE 1.1e37) has no finite area or
    // power, and the light table could not sample it: refused, naming its material.
    std::vector<format::Light> lights;
    const auto add_light = [&](uint32_t kind, uint32_t index, uint32_t material, float power, float area) {
        if (!std::isfinite(power) || !std::isfinite(area)) {
            return Status::error("an emitter with material '" + scene.materials[material].name + "' has surface area " +
                                 std::to_string(area) + " and power " + std::to_string(power) +
                                 ", beyond float range: scale the object down");
        }
        lights.push_back({kind, index, power, area});
        return Status::success();
    };
    const auto triangle_power = [&](const format::Material& m, float area) {
        return luminance(m.emission) * emission_texture_scale(scene, m) * area * 3.14159265f;
    };
    for (uint32_t i = 0; i < world_triangles; ++i) {
        const format::Material& m = materials[attributes[i].material];
        if (!emissive(m) || (duplicated && first_copy[i] == 0)) continue;
        const float area = triangle_area(positions[i]);
        KILN_TRY(add_light(static_cast<uint32_t>(format::LightKind::Triangle), i, attributes[i].material,
                           triangle_power(m, area), area));
    }
    for (uint32_t i = 0; i < analytics.size(); ++i) {
        const format::Material& m = materials[analytics[i].material];
        if (!emissive(m)) continue;
        const float area = analytic_area(analytics[i]);
        KILN_TRY(add_light(static_cast<uint32_t>(format::LightKind::Analytic), i, analytics[i].material,
                           luminance(m.emission) * area * 3.14159265f, area));
    }
    // Each placement of an emissive mesh is its own light per triangle, power and area in world
    // space; instances in leaf order, so the lights stay sorted by (kind word, index).
    std::vector<std::vector<uint32_t>> emissive_in_blas(blas.size());
    for (size_t k = 0; k < blas.size(); ++k) {
        for (uint32_t t = blas[k].first_triangle; t < blas[k].first_triangle + blas[k].triangle_count; ++t)
            if (blas_first_copy[t - world_triangles] != 0 && emissive(materials[attributes[t].material]))
                emissive_in_blas[k].push_back(t);
    }
    for (uint32_t i = 0; i < instances.size(); ++i) {
        const format::Instance& inst = instances[i];
        const format::Blas& b = blas[inst.blas];
        const bool override = inst.material != format::kNone;
        if (override && !emissive(materials[inst.material])) continue;
        if (!override && emissive_in_blas[inst.blas].empty()) continue;
        if (i >= format::kMaxLightInstances)
            return Status::error("more than " + std::to_string(format::kMaxLightInstances) +
                                 " instances before an emissive one: the light table cannot name it");
        const auto add = [&](uint32_t t) {
            const uint32_t material = override ? inst.material : attributes[t].material;
            const float area = instance_triangle_area(inst, positions[t]);
            return add_light(format::instance_light_kind(i), t, material, triangle_power(materials[material], area), area);
        };
        if (override) {
            for (uint32_t t = b.first_triangle; t < b.first_triangle + b.triangle_count; ++t)
                if (blas_first_copy[t - world_triangles] != 0) KILN_TRY(add(t));
        } else {
            for (uint32_t t : emissive_in_blas[inst.blas]) KILN_TRY(add(t));
        }
    }
    summary.lights = lights.size();
    // Lights are in (kind, index) order by construction, as LightSampling requires.
    std::vector<float> light_power;
    float total_light_power = 0.0f;
    for (const format::Light& l : lights) {
        light_power.push_back(l.power);
        total_light_power += l.power;
    }
    const std::vector<format::LightAlias> light_alias = build_alias_table(light_power);

    // Environments: every map baked into one EnvironmentData blob, offsets rebased.
    std::vector<format::EnvironmentMap> environments;
    std::vector<uint8_t> environment_data;
    for (const EnvironmentIR& e : scene.environments) {
        BakedEnvironment baked;
        KILN_TRY(cached_bake_environment(scene.cache, e, baked));
        format::EnvironmentMap map = baked.map;
        const uint64_t base = environment_data.size();
        for (uint32_t l = 0; l < map.mip_count; ++l) map.mip_offsets[l] += base;
        map.marginal_offset += base;
        map.conditional_offset += base;
        map.name = strings.add(e.name);
        map.source_file = strings.add(e.source_file);
        map.select_probability = environment_select_probability(
            map.luminance_integral, lights.empty() ? 0.0f : total_light_power, settings.bounds_min, settings.bounds_max);
        if (environment_data.empty()) environment_data = std::move(baked.bytes); // the usual one map: no copy
        else environment_data.insert(environment_data.end(), baked.bytes.begin(), baked.bytes.end());
        environments.push_back(map);
    }
    summary.environments = environments.size();

    writer.add(SectionKind::SceneSettings, std::span<const format::SceneSettings>(&settings, 1));
    writer.add(SectionKind::Materials, std::span<const format::Material>(materials));
    // The big arrays go in as views: the scene and the BVH outlive the write.
    if (instanced) {
        writer.add_owned(SectionKind::BvhNodes, combine_bvh_nodes(bvh, *options.blas_trees, blas));
    } else {
        writer.add_view(SectionKind::BvhNodes, std::span<const format::BvhNode>(bvh.nodes));
    }
    writer.add_view(SectionKind::TrianglePositions, std::span<const format::TrianglePositions>(positions));
    writer.add_view(SectionKind::TriangleAttributes, std::span<const format::TriangleAttributes>(attributes),
                    format::kSectionRequired, cold);
    writer.add_view(SectionKind::AnalyticPrimitives, std::span<const format::AnalyticPrimitive>(analytics));
    writer.add(SectionKind::Lights, std::span<const format::Light>(lights));
    // Optional shading extras: an older reader renders without normal maps and vertex colours.
    if (!scene.triangle_tangents.empty())
        writer.add_view(SectionKind::TriangleTangents, std::span<const format::TriangleTangents>(scene.triangle_tangents), 0,
                        cold);
    if (!scene.triangle_colors.empty())
        writer.add_view(SectionKind::TriangleColors, std::span<const format::TriangleColors>(scene.triangle_colors), 0,
                        cold);
    // Required: a 1.2 reader would look the set-1 textures up with the first uv set.
    if (uses_uv1)
        writer.add_view(SectionKind::TriangleUvSet1, std::span<const format::TriangleUvSet1>(scene.triangle_uv1),
                        format::kSectionRequired, cold);
    // A reader without light sampling still renders correctly; one without the scene's own
    // environment would not (a black background).
    if (!light_alias.empty()) writer.add(SectionKind::LightSampling, std::span<const format::LightAlias>(light_alias), 0);
    if (!environments.empty()) {
        bool has_default = false;
        for (const format::EnvironmentMap& e : environments) has_default |= (e.flags & format::kEnvironmentDefault) != 0;
        const uint32_t env_flags = has_default ? format::kSectionRequired : 0u;
        writer.add(SectionKind::Environments, std::span<const format::EnvironmentMap>(environments), env_flags);
        writer.add_owned(SectionKind::EnvironmentData, std::move(environment_data), env_flags, cold);
    }
    writer.add(SectionKind::Objects, std::span<const format::ObjectInfo>(objects), 0, cold);
    format::BvhInfo info = bvh.info;
    for (const format::Blas& b : blas) info.depth = std::max(info.depth, b.depth);
    summary.depth = info.depth;
    writer.add(SectionKind::BvhInfo, std::span<const format::BvhInfo>(&info, 1), 0);
    // Optional (flag 0), like the wide tree: a reader without them traverses BvhNodes, over the same leaves.
    std::vector<TreeLayouts> own_layouts;
    if (options.layouts == nullptr) {
        const WideBvhConfig wide_config = wide_bvh_config(bvh.info);
        own_layouts.push_back(tree_layouts(bvh, wide_config, options.wide_bvh));
        if (instanced)
            for (const BvhBuildResult& tree : *options.blas_trees)
                own_layouts.push_back(tree_layouts(tree, wide_config, options.wide_bvh));
    }
    const std::vector<TreeLayouts>& layouts = options.layouts != nullptr ? *options.layouts : own_layouts;
    if (layouts.size() != 1 + blas.size())
        return Status::error("internal error: traversal layouts not one per tree");
    writer.add_owned(SectionKind::TraceBvhNodes, combine_trace_nodes(layouts, blas), 0);
    if (options.wide_bvh) {
        WideBvhResult wide;
        const Status ws = combine_wide_nodes(layouts, blas, wide);
        if (ws.ok()) {
            summary.wide_bvh_nodes = wide.nodes.size();
            writer.add_owned(SectionKind::WideBvhNodes, std::move(wide.nodes), 0);
            summary.wide_bvh_sah = wide.sah_cost;
        } else {
            summary.wide_bvh_skipped = ws.message();
        }
    }
    if (instanced) {
        // Required: a 1.4 reader would miss every instanced mesh.
        for (size_t k = 0; k < blas.size(); ++k) blas[k].name = strings.add(scene.meshes[k].name);
        writer.add(SectionKind::Instances, std::span<const format::Instance>(instances), format::kSectionRequired);
        writer.add(SectionKind::Blas, std::span<const format::Blas>(blas), format::kSectionRequired);
        summary.instances = instances.size();
        summary.blas = blas.size();
        std::vector<uint64_t> unique_triangles(blas.size());
        for (size_t k = 0; k < blas.size(); ++k) {
            const auto begin = blas_first_copy.begin() + (blas[k].first_triangle - world_triangles);
            unique_triangles[k] = static_cast<uint64_t>(std::count(begin, begin + blas[k].triangle_count, uint8_t{1}));
        }
        for (const format::Instance& inst : instances) summary.instanced_triangles += unique_triangles[inst.blas];
    }
    if (!textures.empty()) {
        writer.add(SectionKind::Textures, std::span<const format::TextureInfo>(textures), texture_flags);
        writer.add_pieces(SectionKind::TexturePixels, std::move(texture_pixels), texture_bytes, 1, texture_flags, cold);
    }
    writer.add_section(SectionKind::StringTable, strings.bytes().data(), strings.bytes().size(), 1,
                       format::kSectionRequired, cold);
    return Status::success();
}

} // namespace kiln::compiler
