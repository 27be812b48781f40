#include "compiler/emit.h"

#include <array>
#include <cmath>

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

} // namespace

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
    if (bvh.triangle_order.size() != scene.triangle_positions.size() ||
        bvh.analytic_order.size() != scene.analytics.size()) {
        return Status::error("internal error: BVH order does not cover the scene's primitives");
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

    // Textures: every mip chain appended to one TexturePixels blob, offsets rebased (each chain's
    // size is a multiple of kMipAlignment, so every level stays 16-byte aligned).
    std::vector<format::TextureInfo> textures;
    std::vector<uint8_t> texture_pixels;
    for (const TextureIR& t : scene.textures) {
        format::TextureInfo info = t.info;
        for (uint32_t l = 0; l < info.mip_count && l < format::kMaxMipLevels; ++l)
            info.mip_offsets[l] += texture_pixels.size();
        info.name = strings.add(t.name);
        info.source_file = t.source_file.empty() ? format::kNone : strings.add(t.source_file);
        texture_pixels.insert(texture_pixels.end(), t.pixels.begin(), t.pixels.end());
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

    reorder_in_place(scene.triangle_positions, bvh.triangle_order);
    reorder_in_place(scene.triangle_attributes, bvh.triangle_order);
    reorder_in_place(scene.analytics, bvh.analytic_order);
    const std::vector<format::TrianglePositions>& positions = scene.triangle_positions;
    const std::vector<format::TriangleAttributes>& attributes = scene.triangle_attributes;
    const std::vector<format::AnalyticPrimitive>& analytics = scene.analytics;

    // Every emissive primitive, in leaf order, with its power for later importance sampling.
    std::vector<format::Light> lights;
    for (uint32_t i = 0; i < positions.size(); ++i) {
        const format::Material& m = materials[attributes[i].material];
        if (!emissive(m)) continue;
        const float area = triangle_area(positions[i]);
        lights.push_back({static_cast<uint32_t>(format::LightKind::Triangle), i,
                          luminance(m.emission) * area * 3.14159265f, area});
    }
    for (uint32_t i = 0; i < analytics.size(); ++i) {
        const format::Material& m = materials[analytics[i].material];
        if (!emissive(m)) continue;
        const float area = analytic_area(analytics[i]);
        lights.push_back({static_cast<uint32_t>(format::LightKind::Analytic), i,
                          luminance(m.emission) * area * 3.14159265f, area});
    }
    summary.lights = lights.size();

    writer.add(SectionKind::SceneSettings, std::span<const format::SceneSettings>(&settings, 1));
    writer.add(SectionKind::Materials, std::span<const format::Material>(materials));
    // The big arrays go in as views: the scene and the BVH outlive the write.
    writer.add_view(SectionKind::BvhNodes, std::span<const format::BvhNode>(bvh.nodes));
    writer.add_view(SectionKind::TrianglePositions, std::span<const format::TrianglePositions>(positions));
    writer.add_view(SectionKind::TriangleAttributes, std::span<const format::TriangleAttributes>(attributes),
                    format::kSectionRequired, cold);
    writer.add_view(SectionKind::AnalyticPrimitives, std::span<const format::AnalyticPrimitive>(analytics));
    writer.add(SectionKind::Lights, std::span<const format::Light>(lights));
    writer.add(SectionKind::Objects, std::span<const format::ObjectInfo>(objects), 0, cold);
    writer.add(SectionKind::BvhInfo, std::span<const format::BvhInfo>(&bvh.info, 1), 0);
    if (!textures.empty()) {
        writer.add(SectionKind::Textures, std::span<const format::TextureInfo>(textures), texture_flags);
        writer.add_section(SectionKind::TexturePixels, texture_pixels.data(), texture_pixels.size(), 1,
                           texture_flags, cold);
    }
    writer.add_section(SectionKind::StringTable, strings.bytes().data(), strings.bytes().size(), 1,
                       format::kSectionRequired, cold);
    return Status::success();
}

} // namespace kiln::compiler
