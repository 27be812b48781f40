#include "compiler/emit.h"

#include "compiler/blas_sections.h"
#include "compiler/bvh_trace_layout.h"
#include "compiler/compile_cache_products.h"
#include "compiler/bvh_wide.h"
#include "compiler/emit_instances.h"
#include "compiler/environment_import.h"
#include "compiler/light_tables.h"
#include "compiler/mesh_builder.h"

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

template <class T> std::span<const uint8_t> bytes_of(std::span<const T> a) {
    return {reinterpret_cast<const uint8_t*>(a.data()), a.size_bytes()};
}

/// A section of triangle rows: the world's `world` (`world_triangles` of them), then each Blas's
/// `rows` member. An optional one is given a `fill` row where the world or a Blas has none.
template <class T>
void add_rows(format::KilnWriter& writer, format::SectionKind kind, std::span<const T> world, size_t world_triangles,
              std::span<const std::shared_ptr<const BlasSections>> parts, std::span<const T> BlasSections::*rows,
              uint32_t flags, format::Compression compression, const T& fill = T{}) {
    if (parts.empty()) { // a single-level file: the world's rows as they are
        writer.add_view(kind, world, flags, compression);
        return;
    }
    std::shared_ptr<const std::vector<T>> block; // rows of `fill`, made when needed
    const auto add_fill = [&](std::vector<format::SectionPiece>& pieces, size_t n) {
        if (n == 0) return;
        if (block == nullptr) {
            block = std::make_shared<const std::vector<T>>(std::min<size_t>(n, 4096), fill);
            writer.keep(block);
        }
        append_fill(pieces, block, n);
    };
    std::vector<format::SectionPiece> pieces;
    if (world.empty()) add_fill(pieces, world_triangles);
    else pieces.push_back(bytes_of(world));
    uint64_t count = world_triangles;
    for (const std::shared_ptr<const BlasSections>& p : parts) {
        const std::span<const T> own = (*p).*rows;
        if (own.empty()) add_fill(pieces, p->head.triangle_count);
        else pieces.push_back(p->piece(bytes_of(own)));
        count += p->head.triangle_count;
    }
    writer.add_pieces(kind, std::move(pieces), count, sizeof(T), flags, compression);
}

} // namespace

WideBvhConfig wide_bvh_config(const format::BvhInfo& info) {
    WideBvhConfig config;
    config.traversal_cost = info.traversal_cost;
    config.intersection_cost = info.intersection_cost;
    return config;
}

WideBvhConfig wide_bvh_config(const BvhBuildConfig& tree) {
    WideBvhConfig config;
    config.traversal_cost = tree.traversal_cost;
    config.intersection_cost = tree.intersection_cost;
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

    // The traversal layouts of every tree (the world's, then each Blas's), unless the compile has
    // them (the cache): kept alive for the write, which reads them where they are.
    const bool instanced = !scene.instances.empty();
    if (instanced && (options.blas_trees == nullptr || options.blas_trees->size() != scene.meshes.size() ||
                      bvh.instance_order.size() != scene.instances.size()))
        return Status::error("internal error: instances without their Blas trees or world-tree order");
    const std::vector<TreeLayouts>* layouts_in = options.layouts;
    if (layouts_in == nullptr) {
        const WideBvhConfig wide_config = wide_bvh_config(bvh.info);
        auto own = std::make_shared<std::vector<TreeLayouts>>();
        own->push_back(tree_layouts(bvh, wide_config, options.wide_bvh));
        if (instanced)
            for (const BvhBuildResult& tree : *options.blas_trees)
                own->push_back(tree.nodes.empty() ? TreeLayouts{} : tree_layouts(tree, wide_config, options.wide_bvh));
        layouts_in = own.get();
        writer.keep(std::move(own));
    }
    const std::vector<TreeLayouts>& layouts = *layouts_in;
    if (layouts.size() != 1 + (instanced ? scene.meshes.size() : 0))
        return Status::error("internal error: traversal layouts not one per tree");

    // Instancing: each Blas's sections (compiler/blas_sections.h) after the world's arrays, the
    // instances in world-tree leaf order. The wide tree is written when every tree collapsed.
    const uint32_t world_triangles = static_cast<uint32_t>(scene.triangle_positions.size());
    std::vector<std::shared_ptr<const BlasSections>> parts;
    std::vector<format::Blas> blas;
    std::vector<BlasPlace> places;
    std::vector<format::Instance> instances;
    std::string wide_error = options.wide_bvh ? layouts[0].wide_error : std::string();
    if (instanced) {
        parts = blas_sections(scene, *options.blas_trees, layouts);
        for (const std::shared_ptr<const BlasSections>& part : parts) {
            writer.keep(part);
            if (options.wide_bvh && wide_error.empty()) wide_error = part->wide_error;
            for (uint32_t m : part->materials)
                if (m >= materials.size()) return Status::error("internal error: a Blas names a material out of range");
        }
        const BlasPlace world{world_triangles, static_cast<uint32_t>(bvh.nodes.size()),
                              static_cast<uint32_t>(layouts[0].trace.size()),
                              static_cast<uint32_t>(layouts[0].wide.nodes.size())};
        blas = place_blas(parts, world, options.wide_bvh && wide_error.empty(), places);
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
    // emissive_in_blas[k]: Blas k's emissive first copies (its own indices), looked for only in a
    // Blas that names an emissive material, or that an instance gives one: their rows are read
    // (a cached one's from its entry, checked first).
    std::vector<uint8_t> rows_read(blas.size(), 0);
    for (size_t k = 0; k < blas.size(); ++k)
        rows_read[k] = std::any_of(parts[k]->materials.begin(), parts[k]->materials.end(),
                                   [&](uint32_t m) { return emissive(materials[m]); });
    for (const format::Instance& inst : instances)
        if (inst.material != format::kNone && emissive(materials[inst.material])) rows_read[inst.blas] = 1;
    if (std::find(rows_read.begin(), rows_read.end(), uint8_t{1}) != rows_read.end())
        KILN_TRY(check_cached_sections(scene.cache, scene.meshes));
    std::vector<std::vector<uint32_t>> emissive_in_blas(blas.size());
    for (size_t k = 0; k < blas.size(); ++k) {
        const BlasSections& part = *parts[k];
        if (rows_read[k] == 0) continue;
        for (uint32_t t = 0; t < part.head.triangle_count; ++t)
            if (part.is_first_copy(t) && emissive(materials[part.attributes[t].material])) emissive_in_blas[k].push_back(t);
    }
    for (uint32_t i = 0; i < instances.size(); ++i) {
        const format::Instance& inst = instances[i];
        const format::Blas& b = blas[inst.blas];
        const BlasSections& part = *parts[inst.blas];
        const bool override = inst.material != format::kNone;
        if (override && !emissive(materials[inst.material])) continue;
        if (!override && emissive_in_blas[inst.blas].empty()) continue;
        if (i >= format::kMaxLightInstances)
            return Status::error("more than " + std::to_string(format::kMaxLightInstances) +
                                 " instances before an emissive one: the light table cannot name it");
        const auto add = [&](uint32_t t) { // t: the Blas's own index
            const uint32_t material = override ? inst.material : part.attributes[t].material;
            const float area = instance_triangle_area(inst, part.positions[t]);
            return add_light(format::instance_light_kind(i), b.first_triangle + t, material,
                             triangle_power(materials[material], area), area);
        };
        if (override) {
            for (uint32_t t = 0; t < b.triangle_count; ++t)
                if (part.is_first_copy(t)) KILN_TRY(add(t));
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
    // The big arrays go in as views and pieces: the scene, the trees, their layouts and the Blas
    // sections outlive the write. A Blas's nodes are rebased as they are written.
    {
        std::vector<format::SectionPiece> nodes{bytes_of(std::span<const format::BvhNode>(bvh.nodes))};
        for (size_t k = 0; k < parts.size(); ++k) nodes.push_back(bvh_nodes_piece(*parts[k], places[k]));
        uint64_t count = bvh.nodes.size();
        for (const format::Blas& b : blas) count += b.node_count;
        writer.add_pieces(SectionKind::BvhNodes, std::move(nodes), count, sizeof(format::BvhNode));
    }
    const std::span<const std::shared_ptr<const BlasSections>> blas_parts(parts);
    add_rows(writer, SectionKind::TrianglePositions, std::span<const format::TrianglePositions>(positions), world_triangles,
             blas_parts, &BlasSections::positions, format::kSectionRequired, Compression::None);
    add_rows(writer, SectionKind::TriangleAttributes, std::span<const format::TriangleAttributes>(attributes),
             world_triangles, blas_parts, &BlasSections::attributes, format::kSectionRequired, cold);
    writer.add_view(SectionKind::AnalyticPrimitives, std::span<const format::AnalyticPrimitive>(analytics));
    writer.add(SectionKind::Lights, std::span<const format::Light>(lights));
    // Optional shading extras: an older reader renders without normal maps and vertex colours.
    // Written when the world or any Blas has them, every triangle then having a row.
    const auto any_part = [&](uint32_t BlasSectionsHead::*has) {
        return std::any_of(parts.begin(), parts.end(), [&](const auto& p) { return p->head.*has != 0; });
    };
    if (!scene.triangle_tangents.empty() || any_part(&BlasSectionsHead::tangents))
        add_rows(writer, SectionKind::TriangleTangents, std::span<const format::TriangleTangents>(scene.triangle_tangents),
                 world_triangles, blas_parts, &BlasSections::tangents, 0, cold, format::TriangleTangents{});
    if (!scene.triangle_colors.empty() || any_part(&BlasSectionsHead::colors))
        add_rows(writer, SectionKind::TriangleColors, std::span<const format::TriangleColors>(scene.triangle_colors),
                 world_triangles, blas_parts, &BlasSections::colors, 0, cold, white_triangle());
    // Required: a 1.2 reader would look the set-1 textures up with the first uv set.
    if (uses_uv1)
        add_rows(writer, SectionKind::TriangleUvSet1, std::span<const format::TriangleUvSet1>(scene.triangle_uv1),
                 world_triangles, blas_parts, &BlasSections::uv1, format::kSectionRequired, cold, format::TriangleUvSet1{});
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
    {
        std::vector<format::SectionPiece> trace{bytes_of(std::span<const format::TraceNode>(layouts[0].trace))};
        uint64_t count = layouts[0].trace.size();
        for (size_t k = 0; k < parts.size(); ++k) {
            trace.push_back(trace_nodes_piece(*parts[k], places[k]));
            count += parts[k]->head.trace_count;
        }
        writer.add_pieces(SectionKind::TraceBvhNodes, std::move(trace), count, sizeof(format::TraceNode), 0);
    }
    if (options.wide_bvh && wide_error.empty()) {
        const std::vector<format::WideBvhNode>& world_wide = layouts[0].wide.nodes;
        std::vector<format::SectionPiece> wide{bytes_of(std::span<const format::WideBvhNode>(world_wide))};
        uint64_t count = world_wide.size();
        for (size_t k = 0; k < parts.size(); ++k) {
            wide.push_back(wide_nodes_piece(*parts[k], places[k]));
            count += parts[k]->head.wide_count;
        }
        summary.wide_bvh_nodes = count;
        summary.wide_bvh_sah = layouts[0].wide.sah_cost;
        writer.add_pieces(SectionKind::WideBvhNodes, std::move(wide), count, sizeof(format::WideBvhNode), 0);
    } else if (options.wide_bvh) {
        summary.wide_bvh_skipped = wide_error;
    }
    if (instanced) {
        // Required: a 1.4 reader would miss every instanced mesh.
        for (size_t k = 0; k < blas.size(); ++k) blas[k].name = strings.add(scene.meshes[k].name);
        writer.add(SectionKind::Instances, std::span<const format::Instance>(instances), format::kSectionRequired);
        writer.add(SectionKind::Blas, std::span<const format::Blas>(blas), format::kSectionRequired);
        summary.instances = instances.size();
        summary.blas = blas.size();
        for (const format::Instance& inst : instances) summary.instanced_triangles += parts[inst.blas]->head.unique_triangles;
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
