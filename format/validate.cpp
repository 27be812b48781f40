#include "format/validate.h"

#include "format/checksum.h"
#include "format/parallel.h"
#include "format/reader.h"
#include "format/validate_support.h"

#include <algorithm>
#include <atomic>
#include <functional>
#include <thread>
#include <vector>
#include <cmath>
#include <cstring>
#include <string>

namespace kiln::format {

namespace {

std::string section_label(const SectionEntry& e, size_t row) {
    return "section " + std::to_string(row) + " (" + section_kind_name(e.kind) + ")";
}

bool known_kind(uint32_t kind) {
    return is_known_section_kind(kind);
}

/// sizeof the element of a known kind (StringTable: 1).
uint32_t expected_stride(uint32_t kind) {
    switch (static_cast<SectionKind>(kind)) {
    case SectionKind::SceneSettings: return sizeof(SceneSettings);
    case SectionKind::Materials: return sizeof(Material);
    case SectionKind::AnalyticPrimitives: return sizeof(AnalyticPrimitive);
    case SectionKind::TrianglePositions: return sizeof(TrianglePositions);
    case SectionKind::TriangleAttributes: return sizeof(TriangleAttributes);
    case SectionKind::BvhNodes: return sizeof(BvhNode);
    case SectionKind::StringTable: return 1;
    case SectionKind::Objects: return sizeof(ObjectInfo);
    case SectionKind::Lights: return sizeof(Light);
    case SectionKind::BvhInfo: return sizeof(BvhInfo);
    case SectionKind::Textures: return sizeof(TextureInfo);
    case SectionKind::TexturePixels: return 1;
    case SectionKind::TriangleTangents: return sizeof(TriangleTangents);
    case SectionKind::TriangleColors: return sizeof(TriangleColors);
    case SectionKind::TriangleUvSet1: return sizeof(TriangleUvSet1);
    case SectionKind::Environments: return sizeof(EnvironmentMap);
    case SectionKind::EnvironmentData: return 1;
    case SectionKind::LightSampling: return sizeof(LightAlias);
    case SectionKind::WideBvhNodes: return sizeof(WideBvhNode);
    case SectionKind::TraceBvhNodes: return sizeof(TraceNode);
    case SectionKind::Instances: return sizeof(Instance);
    case SectionKind::Blas: return sizeof(Blas);
    default: break; // reserved kinds: not known yet (is_known_section_kind)
    }
    return 0;
}

Status check_settings(const Checker& c, std::span<const SceneSettings> s) {
    if (s.size() != 1) return c.fail("SceneSettings", "expected exactly 1 element");
    const SceneSettings& v = s[0];
    const std::string where = "SceneSettings";
    if (v.width == 0 || v.height == 0 || v.width > 65536 || v.height > 65536) {
        return c.fail(where, "resolution " + std::to_string(v.width) + "x" +
                                 std::to_string(v.height) + " out of range [1, 65536]");
    }
    if (v.samples_per_pixel == 0) return c.fail(where, "samples_per_pixel is 0");
    if (v.max_depth == 0 || v.max_depth > 4096) return c.fail(where, "max_depth out of range [1, 4096]");
    const float* floats[] = {v.eye, v.lookat, v.up, v.bounds_min, v.bounds_max};
    for (const float* f : floats) {
        if (!finite_all(f, 3)) return c.fail(where, "non-finite vector");
    }
    if (!(v.fovy_degrees > 0.0f && v.fovy_degrees < 90.0f)) return c.fail(where, "fovy_degrees out of (0, 90)");
    if (!(v.lens_radius >= 0.0f) || !std::isfinite(v.lens_radius)) return c.fail(where, "bad lens_radius");
    if (!(v.focal_distance > 0.0f) || !std::isfinite(v.focal_distance)) return c.fail(where, "bad focal_distance");
    if (!c.string_ok(v.output_name) || !c.string_ok(v.source_file) || !c.string_ok(v.generator)) {
        return c.fail(where, "string id out of range");
    }
    return Status::success();
}

Status check_materials(const Checker& c, std::span<const Material> m, size_t texture_count) {
    if (m.empty()) return c.fail("Materials", "no materials");
    for (size_t i = 0; i < m.size(); ++i) {
        const Material& v = m[i];
        const std::string where = "Materials[" + std::to_string(i) + "]";
        if (v.type >= kMaterialTypeCount) return c.fail(where, "unknown material type " + std::to_string(v.type));
        if (!finite_all(v.base_color, 3) || !finite_all(v.emission, 3)) return c.fail(where, "non-finite colour");
        const float scalars[] = {v.ior, v.roughness, v.metallic, v.reflection_odds, v.transmission,
                                 v.normal_scale, v.alpha_cutoff};
        if (!finite_all(scalars, std::size(scalars))) return c.fail(where, "non-finite parameter");
        if (!(v.ior > 0.0f)) return c.fail(where, "ior must be > 0");
        if (v.roughness < 0.0f || v.roughness > 1.0f) return c.fail(where, "roughness outside [0, 1]");
        if (v.metallic < 0.0f || v.metallic > 1.0f) return c.fail(where, "metallic outside [0, 1]");
        if (v.reflection_odds > 1.0f) return c.fail(where, "reflection_odds > 1");
        if (v.alpha_mode >= kAlphaModeCount) return c.fail(where, "unknown alpha_mode " + std::to_string(v.alpha_mode));
        if (!(v.base_alpha >= 0.0f && v.base_alpha <= 1.0f)) return c.fail(where, "base_alpha outside [0, 1]");
        if (!c.string_ok(v.name)) return c.fail(where, "name string id out of range");
        const uint32_t textures[] = {v.base_color_texture, v.metal_rough_texture, v.normal_texture,
                                     v.emission_texture};
        for (uint32_t t : textures) {
            if (t != kNone && t >= texture_count) {
                return c.fail(where, "texture id " + std::to_string(t) + " out of range (" +
                                         std::to_string(texture_count) + " textures)");
            }
        }
    }
    return Status::success();
}

/// Every texture's levels: sizes that halve, 16-byte aligned offsets, bytes inside TexturePixels.
Status check_textures(const Checker& c, std::span<const TextureInfo> t, uint64_t pixel_bytes) {
    for (size_t i = 0; i < t.size(); ++i) {
        const TextureInfo& v = t[i];
        const std::string where = "Textures[" + std::to_string(i) + "]";
        if (v.width == 0 || v.height == 0 || v.width > 65536 || v.height > 65536) {
            return c.fail(where, "size " + std::to_string(v.width) + "x" + std::to_string(v.height) +
                                     " out of range [1, 65536]");
        }
        uint32_t full_chain = 1;
        while (mip_extent(v.width, full_chain - 1) > 1 || mip_extent(v.height, full_chain - 1) > 1) ++full_chain;
        if (v.mip_count == 0 || v.mip_count > kMaxMipLevels || v.mip_count > full_chain) {
            return c.fail(where, "mip_count " + std::to_string(v.mip_count) + " outside [1, " +
                                     std::to_string(std::min(full_chain, kMaxMipLevels)) + "]");
        }
        if (v.format >= kTextureFormatCount) return c.fail(where, "unknown format " + std::to_string(v.format));
        if (v.wrap_s >= kTextureWrapCount || v.wrap_t >= kTextureWrapCount) return c.fail(where, "unknown wrap mode");
        if (!c.string_ok(v.name) || !c.string_ok(v.source_file)) return c.fail(where, "string id out of range");
        if ((v.flags & ~uint32_t{kTextureTransformed}) != 0) return c.fail(where, "unknown flags");
        if (!finite_all(v.uv_transform, 6)) return c.fail(where, "non-finite uv_transform");
        for (uint32_t l = 0; l < kMaxMipLevels; ++l) {
            const uint64_t offset = v.mip_offsets[l];
            if (l >= v.mip_count) {
                if (offset != 0) return c.fail(where, "unused mip level " + std::to_string(l) + " has an offset");
                continue;
            }
            const uint64_t bytes = uint64_t{mip_extent(v.width, l)} * mip_extent(v.height, l) * 4u;
            if (offset % kMipAlignment != 0) {
                return c.fail(where, "mip level " + std::to_string(l) + " offset not 16-byte aligned");
            }
            if (offset > pixel_bytes || bytes > pixel_bytes - offset) {
                return c.fail(where, "mip level " + std::to_string(l) + " bytes [" + std::to_string(offset) + ", +" +
                                         std::to_string(bytes) + ") outside TexturePixels (" +
                                         std::to_string(pixel_bytes) + " bytes)");
            }
        }
    }
    return Status::success();
}

Status check_primitives(const Checker& c, std::span<const AnalyticPrimitive> a,
                        std::span<const TrianglePositions> tp, std::span<const TriangleAttributes> ta,
                        uint32_t material_count, size_t object_count) {
    for (size_t i = 0; i < a.size(); ++i) {
        const AnalyticPrimitive& v = a[i];
        const auto where = [&] { return std::string("AnalyticPrimitives[" + std::to_string(i) + "]"); };
        if (v.type > static_cast<uint32_t>(AnalyticType::Box)) return c.fail(where(), "unknown shape type");
        if (v.material >= material_count) return c.fail(where(), "material index " + std::to_string(v.material) + " out of range");
        if (v.object != kNone && v.object >= object_count) return c.fail(where(), "object index out of range");
        if (!finite_all(v.world_from_object, 12) || !finite_all(v.object_from_world, 12) ||
            !finite_all(v.bounds_min, 3) || !finite_all(v.bounds_max, 3)) {
            return c.fail(where(), "non-finite transform or bounds");
        }
    }
    if (tp.size() != ta.size()) {
        return c.fail("TriangleAttributes", std::to_string(ta.size()) + " elements for " +
                                                std::to_string(tp.size()) + " triangles");
    }
    for (size_t i = 0; i < tp.size(); ++i) {
        if (!finite_all(tp[i].p0, 3) || !finite_all(tp[i].p1, 3) || !finite_all(tp[i].p2, 3)) {
            return c.fail("TrianglePositions[" + std::to_string(i) + "]", "non-finite vertex");
        }
        const TriangleAttributes& t = ta[i];
        if (t.material >= material_count) {
            return c.fail("TriangleAttributes[" + std::to_string(i) + "]",
                          "material index " + std::to_string(t.material) + " out of range");
        }
        if (!finite_all(t.n0, 3) || !finite_all(t.n1, 3) || !finite_all(t.n2, 3) ||
            !finite_all(t.uv0, 2) || !finite_all(t.uv1, 2) || !finite_all(t.uv2, 2)) {
            return c.fail("TriangleAttributes[" + std::to_string(i) + "]", "non-finite attribute");
        }
    }
    return Status::success();
}

/// One tree of BvhNodes: from `tree.root`, children inside its node range (its padding node
/// root + 1 never reached), at most kMaxBvhDepth levels (exactly Blas::depth for a Blas), every
/// node reached once (`node_seen` is shared by the trees of the array), leaves marked in `leaves`.
Status check_binary_tree(const Checker& c, std::span<const BvhNode> nodes, const TreeScope& tree,
                         std::vector<uint8_t>& node_seen, LeafCoverage& leaves) {
    if (tree.node_end < uint64_t{tree.root} + 2 || tree.node_end > nodes.size()) {
        return c.fail("BvhNodes", "needs at least 2 nodes (root and padding)");
    }
    struct Item {
        uint32_t node;
        uint32_t depth;
    };
    std::vector<Item> stack;
    stack.push_back({tree.root, 0});
    node_seen[tree.root] = 1;
    node_seen[tree.root + 1] = 1;
    uint64_t reached = 2;
    uint32_t deepest = 0;
    const std::string suffix = tree.bottom_level ? " (" + tree.label + ")" : "";
    while (!stack.empty()) {
        const Item it = stack.back();
        stack.pop_back();
        const BvhNode& n = nodes[it.node];
        const auto where = [&] { return "BvhNodes[" + std::to_string(it.node) + "]" + suffix; };
        if (!finite_all(n.bounds_min, 3) || !finite_all(n.bounds_max, 3)) return c.fail(where(), "non-finite bounds");
        for (int k = 0; k < 3; ++k) {
            if (n.bounds_min[k] > n.bounds_max[k]) return c.fail(where(), "inverted bounds");
        }
        if (n.count == 0) {
            const uint64_t first = n.first;
            if (first < uint64_t{tree.root} + 2 || first % 2 != 0 || first + 1 >= tree.node_end) {
                return c.fail(where(), "child index " + std::to_string(first) + " out of range or odd");
            }
            if (it.depth + 1 > kMaxBvhDepth) return c.fail(where(), "tree deeper than " + std::to_string(kMaxBvhDepth));
            for (uint64_t child = first; child <= first + 1; ++child) {
                if (node_seen[child]) return c.fail(where(), "node " + std::to_string(child) + " reached twice (cycle or shared child)");
                node_seen[child] = 1;
                ++reached;
                stack.push_back({static_cast<uint32_t>(child), it.depth + 1});
            }
            continue;
        }
        LeafKind kind;
        if (!leaf_kind_of((n.count & kLeafAnalyticBit) != 0, (n.count & kLeafInstanceBit) != 0, kind)) {
            return c.fail(where(), "leaf flagged both analytic and instance");
        }
        KILN_TRY(leaves.mark(c, tree, where, kind, n.first, n.count & kLeafCountMask));
        deepest = std::max(deepest, it.depth);
    }
    const uint64_t size = tree.node_end - tree.root;
    if (reached != size) {
        return c.fail("BvhNodes" + suffix, std::to_string(size - reached) + " nodes unreachable from the root");
    }
    if (tree.depth != kNone && deepest != tree.depth) {
        return c.fail(tree.label, "tree depth " + std::to_string(deepest) + ", the entry says " + std::to_string(tree.depth));
    }
    return Status::success();
}

} // namespace

/// Each tree of BvhNodes (the world tree, then every Blas's) a tree over its node range with
/// every primitive in exactly one leaf. O(nodes + primitives).
Status check_binary_trees(const Checker& c, std::span<const BvhNode> nodes, const TreeLayout& layout,
                          size_t triangles, size_t analytics, size_t instances) {
    if (layout.world_triangles + analytics + instances == 0) return c.fail("BvhNodes", "scene has no primitives");
    if (nodes.size() < 2) return c.fail("BvhNodes", "needs at least 2 nodes (root and padding)");
    if (nodes.size() > 0xfffffffeu) return c.fail("BvhNodes", "too many nodes");
    std::vector<uint8_t> node_seen(nodes.size(), 0);
    LeafCoverage leaves("BvhNodes", triangles, analytics, instances);
    for (const TreeScope& tree : layout.binary) KILN_TRY(check_binary_tree(c, nodes, tree, node_seen, leaves));
    return leaves.check_complete(c);
}

const std::span<const uint8_t>* SectionViews::find(SectionKind kind) const {
    for (size_t i = 0; i < table.size(); ++i) {
        if (table[i].kind == static_cast<uint32_t>(kind)) return &bytes[i];
    }
    return nullptr;
}

Status validate_layout(std::span<const uint8_t> file, const std::string& name) {
    auto fail = [&](const std::string& what) { return Status::error(name + ": " + what); };
    if (file.size() < sizeof(FileHeader)) {
        return fail("truncated: " + std::to_string(file.size()) + " bytes, the header alone needs " +
                    std::to_string(sizeof(FileHeader)));
    }
    FileHeader h;
    std::memcpy(&h, file.data(), sizeof(h));
    if (std::memcmp(h.magic, kMagic, sizeof(kMagic)) != 0) return fail("not a .kiln file (bad magic)");
    if (h.version_major != kVersionMajor) {
        return fail("format version " + std::to_string(h.version_major) + "." + std::to_string(h.version_minor) +
                    ", this reader reads " + std::to_string(kVersionMajor) + ".x");
    }
    if (xxhash64(file.data(), offsetof(FileHeader, header_checksum)) != h.header_checksum) {
        return fail("header checksum mismatch (corrupted header)");
    }
    if (h.header_size != sizeof(FileHeader)) return fail("header: header_size " + std::to_string(h.header_size));
    if (h.file_size != file.size()) {
        return fail("header says " + std::to_string(h.file_size) + " bytes, file has " +
                    std::to_string(file.size()) + (file.size() < h.file_size ? " (truncated)" : ""));
    }
    if (h.section_entry_size != sizeof(SectionEntry)) return fail("header: section_entry_size " + std::to_string(h.section_entry_size));
    if (h.section_table_offset % kSectionAlignment != 0 || h.section_table_offset < sizeof(FileHeader)) {
        return fail("header: misaligned section table offset");
    }
    if (h.section_count > (file.size() - h.section_table_offset) / sizeof(SectionEntry) ||
        h.section_table_offset > file.size()) {
        return fail("section table (" + std::to_string(h.section_count) + " rows) runs past the end of the file");
    }
    const uint64_t table_end = h.section_table_offset + uint64_t{h.section_count} * sizeof(SectionEntry);
    if (xxhash64(file.data() + h.section_table_offset, table_end - h.section_table_offset) !=
        h.section_table_checksum) {
        return fail("section table checksum mismatch (corrupted table)");
    }
    const auto* table = reinterpret_cast<const SectionEntry*>(file.data() + h.section_table_offset);
    std::vector<std::pair<uint64_t, uint64_t>> ranges;
    std::vector<uint32_t> kinds_seen;
    std::vector<uint32_t> to_hash; ///< rows whose placement checked out, hashed after the loop
    for (uint32_t i = 0; i < h.section_count; ++i) {
        const SectionEntry& e = table[i];
        const std::string label = section_label(e, i);
        const bool known = known_kind(e.kind);
        if (!known && (e.flags & kSectionRequired) == 0) continue; // skipped, per the minor-version rule
        if (!known) return fail(label + ": required section of a kind this reader does not know (written by a newer Kiln?)");
        if (std::find(kinds_seen.begin(), kinds_seen.end(), e.kind) != kinds_seen.end()) {
            return fail(label + ": duplicate section kind");
        }
        kinds_seen.push_back(e.kind);
        if (e.alignment != kSectionAlignment && e.alignment != kPageAlignment) return fail(label + ": bad alignment " + std::to_string(e.alignment));
        if (e.offset % e.alignment != 0) return fail(label + ": offset " + std::to_string(e.offset) + " not aligned to " + std::to_string(e.alignment));
        if (e.offset < table_end || e.offset > file.size() || e.stored_size > file.size() - e.offset) {
            return fail(label + ": bytes [" + std::to_string(e.offset) + ", +" + std::to_string(e.stored_size) +
                        ") outside the file's data area (truncated or corrupted)");
        }
        if (e.element_stride == 0 || e.element_count > UINT64_MAX / e.element_stride ||
            e.element_count * e.element_stride != e.uncompressed_size) {
            return fail(label + ": element_count * element_stride != uncompressed_size");
        }
        if (e.element_stride != expected_stride(e.kind)) {
            return fail(label + ": element stride " + std::to_string(e.element_stride) + ", expected " +
                        std::to_string(expected_stride(e.kind)));
        }
        if (e.compression == static_cast<uint32_t>(Compression::None)) {
            if (e.stored_size != e.uncompressed_size) return fail(label + ": stored size differs from uncompressed size");
        } else if (e.compression != static_cast<uint32_t>(Compression::Zstd)) {
            return fail(label + ": unknown compression " + std::to_string(e.compression));
        }
        to_hash.push_back(i);
        ranges.emplace_back(e.offset, e.offset + e.stored_size);
    }
    // Checksums of the sections side by side on large files, reported in table order.
    std::vector<uint8_t> hash_ok(to_hash.size(), 0);
    auto hash_one = [&](size_t k) {
        const SectionEntry& e = table[to_hash[k]];
        hash_ok[k] = xxhash64(file.data() + e.offset, e.stored_size) == e.checksum ? 1 : 0;
    };
    if (file.size() >= (uint64_t{64} << 20) && to_hash.size() > 1) {
        // Largest first, so the longest hash starts at once.
        std::vector<size_t> order(to_hash.size());
        for (size_t k = 0; k < order.size(); ++k) order[k] = k;
        std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
            return table[to_hash[a]].stored_size > table[to_hash[b]].stored_size;
        });
        std::atomic<size_t> next{0};
        const uint32_t threads = std::min<uint32_t>(static_cast<uint32_t>(order.size()),
                                                    std::max(1u, std::thread::hardware_concurrency()));
        run_on_threads(threads, [&](uint32_t) {
            for (size_t k = next++; k < order.size(); k = next++) hash_one(order[k]);
        });
    } else {
        for (size_t k = 0; k < to_hash.size(); ++k) hash_one(k);
    }
    for (size_t k = 0; k < to_hash.size(); ++k) {
        if (hash_ok[k] == 0) return fail(section_label(table[to_hash[k]], to_hash[k]) + ": checksum mismatch (corrupted data)");
    }
    std::sort(ranges.begin(), ranges.end());
    for (size_t i = 1; i < ranges.size(); ++i) {
        if (ranges[i].first < ranges[i - 1].second) return fail("sections overlap at byte " + std::to_string(ranges[i].first));
    }
    return Status::success();
}

Status validate_contents(const SectionViews& views, const std::string& name) {
    const auto* strings = views.find(SectionKind::StringTable);
    if (strings == nullptr || strings->empty() || strings->back() != 0) {
        return Status::error(name + ": StringTable: missing, empty or not NUL-terminated");
    }
    const Checker c{name, *strings};
    for (SectionKind required : {SectionKind::SceneSettings, SectionKind::Materials, SectionKind::BvhNodes}) {
        if (views.find(required) == nullptr) {
            return Status::error(name + ": missing required section " + section_kind_name(static_cast<uint32_t>(required)));
        }
    }
    const auto materials = typed<Material>(views.find(SectionKind::Materials));
    const auto analytics = typed<AnalyticPrimitive>(views.find(SectionKind::AnalyticPrimitives));
    const auto tri_pos = typed<TrianglePositions>(views.find(SectionKind::TrianglePositions));
    const auto tri_attr = typed<TriangleAttributes>(views.find(SectionKind::TriangleAttributes));
    const auto objects = typed<ObjectInfo>(views.find(SectionKind::Objects));

    KILN_TRY(check_settings(c, typed<SceneSettings>(views.find(SectionKind::SceneSettings))));
    const auto textures = typed<TextureInfo>(views.find(SectionKind::Textures));
    const auto* texture_pixels = views.find(SectionKind::TexturePixels);
    KILN_TRY(check_textures(c, textures, texture_pixels == nullptr ? 0 : texture_pixels->size()));
    KILN_TRY(check_materials(c, materials, textures.size()));
    if (analytics.size() > 0x7fffffffu || tri_pos.size() > 0x7fffffffu) {
        return c.fail("primitives", "more than 2^31 primitives");
    }
    for (size_t i = 0; i < objects.size(); ++i) {
        const ObjectInfo& o = objects[i];
        const std::string where = "Objects[" + std::to_string(i) + "]";
        if (o.kind > static_cast<uint32_t>(ObjectKind::Mesh)) return c.fail(where, "unknown object kind");
        if (!c.string_ok(o.name) || !c.string_ok(o.source_file)) return c.fail(where, "string id out of range");
        if (o.material != kNone && o.material >= materials.size()) return c.fail(where, "material index out of range");
    }
    if (const auto* info = views.find(SectionKind::BvhInfo); info != nullptr && info->size() != sizeof(BvhInfo)) {
        return c.fail("BvhInfo", "expected exactly 1 element");
    }
    // The Blas table splits the node and triangle arrays into trees; the walks below rely on it.
    TreeLayout layout;
    KILN_TRY(plan_trees(c, views, layout));
    KILN_TRY(check_instances(c, views));
    KILN_TRY(check_lights(c, views, layout));
    // The checks over the big arrays read disjoint sections and only their own memory: run them side
    // by side (time to first sample on multi-million-triangle files), and report the first failure
    // in this fixed order, so a file's message does not depend on the machine.
    const std::function<Status()> checks[] = {
        [&] { return check_primitives(c, analytics, tri_pos, tri_attr, static_cast<uint32_t>(materials.size()), objects.size()); },
        [&] { return check_triangle_shading(c, views, tri_pos.size()); },
        [&] { return validate_environment_sections(views, name); },
        [&] { return check_wide_trees(c, views, layout); },
        [&] { return check_trace_trees(c, views, layout); },
        [&] {
            return check_binary_trees(c, typed<BvhNode>(views.find(SectionKind::BvhNodes)), layout, tri_pos.size(),
                                      analytics.size(), typed<Instance>(views.find(SectionKind::Instances)).size());
        },
    };
    constexpr uint32_t kChecks = sizeof(checks) / sizeof(checks[0]);
    std::vector<Status> results(kChecks, Status::success());
    // Small files: one thread (starting threads would cost more than the checks).
    const bool parallel = tri_pos.size() + analytics.size() > 65536;
    if (parallel) {
        std::atomic<uint32_t> next{0};
        run_on_threads(std::min(kChecks, std::max(1u, std::thread::hardware_concurrency())), [&](uint32_t) {
            for (uint32_t i = next++; i < kChecks; i = next++) results[i] = checks[i]();
        });
    }
    for (uint32_t i = 0; i < kChecks; ++i) {
        if (!parallel) results[i] = checks[i]();
        KILN_TRY(results[i]);
    }
    return Status::success();
}

} // namespace kiln::format
