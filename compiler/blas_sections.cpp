#include "compiler/blas_sections.h"

#include "compiler/compile_cache_blas.h"

#include <algorithm>
#include <cstddef>
#include <cstring>

namespace kiln::compiler {

namespace {

/// The gathered rows a BlasSections of this compile points into.
struct GatheredRows {
    TriangleArrays rows;
    std::vector<uint8_t> first_copy;
};

/// part[order[i]] for each i (`order` may repeat indices: SBVH copies); nothing for an empty part.
template <class T> std::vector<T> gathered(const std::vector<T>& part, const std::vector<uint32_t>& order) {
    std::vector<T> out;
    if (part.empty()) return out;
    out.reserve(order.size());
    for (uint32_t t : order) out.push_back(part[t]);
    return out;
}

template <class T> std::span<const uint8_t> bytes_of(std::span<const T> a) {
    return {reinterpret_cast<const uint8_t*>(a.data()), a.size_bytes()};
}

/// The uint32_t field at `offset` of the element at `p` (chunk buffers hold bytes, not objects:
/// only the fields a rebase reads and writes are touched).
uint32_t load_u32(const uint8_t* p, size_t offset) {
    uint32_t v;
    std::memcpy(&v, p + offset, sizeof(v));
    return v;
}

void store_u32(uint8_t* p, size_t offset, uint32_t v) { std::memcpy(p + offset, &v, sizeof(v)); }

/// A piece of `a` whose elements pass through `rebase(bytes, count, first element)` as written.
template <class T, class Rebase>
format::SectionPiece rebased_piece(const BlasSections& s, std::span<const T> a, Rebase rebase) {
    format::SectionPiece piece = s.piece(bytes_of(a));
    piece.rewrite = [rebase](uint64_t offset, std::span<uint8_t> bytes) {
        rebase(bytes.data(), bytes.size() / sizeof(T), static_cast<size_t>(offset / sizeof(T)));
    };
    piece.rewrite_stride = sizeof(T);
    return piece;
}

} // namespace

format::SectionPiece BlasSections::piece(std::span<const uint8_t> bytes) const {
    return entry != nullptr ? entry->piece(bytes) : format::SectionPiece(bytes);
}

std::shared_ptr<const BlasSections> gather_blas_sections(const TriangleArrays& rows, const BvhBuildResult& tree,
                                                         const TreeLayouts& layouts, const BlasSectionsHead& head_in) {
    const std::vector<uint32_t>& order = tree.triangle_order;
    auto owned = std::make_shared<GatheredRows>();
    owned->rows.positions = gathered(rows.positions, order);
    owned->rows.attributes = gathered(rows.attributes, order);
    owned->rows.tangents = gathered(rows.tangents, order);
    owned->rows.colors = gathered(rows.colors, order);
    owned->rows.uv1 = gathered(rows.uv1, order);
    std::vector<uint8_t> seen(rows.positions.size(), 0);
    std::vector<uint8_t>& first_copy = owned->first_copy;
    first_copy.resize(order.size());
    uint32_t unique = 0;
    for (size_t i = 0; i < order.size(); ++i) {
        first_copy[i] = seen[order[i]] == 0 ? 1 : 0;
        unique += first_copy[i];
        seen[order[i]] = 1;
    }
    if (unique == order.size()) first_copy.clear(); // every row a first copy: no flags needed

    auto s = std::make_shared<BlasSections>();
    BlasSectionsHead& h = s->head;
    h = head_in;
    h.triangle_count = static_cast<uint32_t>(order.size());
    h.unique_triangles = unique;
    h.depth = tree.info.depth;
    h.node_count = static_cast<uint32_t>(tree.nodes.size());
    h.trace_count = static_cast<uint32_t>(layouts.trace.size());
    h.wide_count = static_cast<uint32_t>(layouts.wide.nodes.size());
    h.tangents = owned->rows.tangents.empty() ? 0 : 1;
    h.colors = owned->rows.colors.empty() ? 0 : 1;
    h.uv1 = owned->rows.uv1.empty() ? 0 : 1;
    h.first_copies = first_copy.empty() ? 0 : 1;
    for (int a = 0; a < 3; ++a) {
        h.root_min[a] = tree.nodes[0].bounds_min[a];
        h.root_max[a] = tree.nodes[0].bounds_max[a];
    }
    // The distinct materials: a mesh has few, in runs.
    const uint32_t* last = nullptr;
    for (const format::TriangleAttributes& t : owned->rows.attributes) {
        if (last != nullptr && *last == t.material) continue;
        last = &t.material;
        if (std::find(s->materials.begin(), s->materials.end(), t.material) == s->materials.end())
            s->materials.push_back(t.material);
    }
    std::sort(s->materials.begin(), s->materials.end());
    s->wide_error = layouts.wide_error;
    s->positions = owned->rows.positions;
    s->attributes = owned->rows.attributes;
    s->tangents = owned->rows.tangents;
    s->colors = owned->rows.colors;
    s->uv1 = owned->rows.uv1;
    s->first_copy = first_copy;
    s->nodes = tree.nodes;
    s->trace = layouts.trace;
    s->wide = layouts.wide.nodes;
    s->storage = std::move(owned);
    return s;
}

std::vector<std::shared_ptr<const BlasSections>> blas_sections(SceneIR& scene, const std::vector<BvhBuildResult>& trees,
                                                               std::span<const TreeLayouts> layouts) {
    std::vector<std::shared_ptr<const BlasSections>> out;
    for (size_t k = 0; k < scene.meshes.size(); ++k) {
        MeshIR& mesh = scene.meshes[k];
        if (mesh.sections != nullptr) {
            out.push_back(mesh.sections);
            continue;
        }
        BlasSectionsHead head;
        head.mesh_triangles = static_cast<uint32_t>(mesh.triangles.positions.size());
        head.dropped = mesh.dropped;
        std::copy(mesh.bounds_min, mesh.bounds_min + 3, head.mesh_min);
        std::copy(mesh.bounds_max, mesh.bounds_max + 3, head.mesh_max);
        out.push_back(gather_blas_sections(mesh.triangles, trees[k], layouts[k + 1], head));
        if (scene.cache != nullptr && mesh.has_sections_key) store_blas_sections(*scene.cache, mesh.sections_key, *out.back());
        mesh.triangles = TriangleArrays{};
    }
    return out;
}

Status check_cached_sections(CompileCache* cache, const std::vector<MeshIR>& meshes) {
    bool bad = false;
    for (const MeshIR& mesh : meshes) {
        if (mesh.sections == nullptr || mesh.sections->check()) continue;
        if (cache != nullptr)
            cache->stale(CacheKind::BlasSections, mesh.sections->key, "corrupt (its payload checksum does not match)");
        bad = true;
    }
    if (!bad) return Status::success();
    return Status::error("a compile cache entry turned out corrupt (its warning names it): compiling again without it");
}

std::vector<format::Blas> place_blas(std::span<const std::shared_ptr<const BlasSections>> parts, const BlasPlace& world,
                                     bool wide, std::vector<BlasPlace>& places) {
    std::vector<format::Blas> blas;
    places.clear();
    BlasPlace at = world;
    for (const std::shared_ptr<const BlasSections>& part : parts) {
        const BlasSectionsHead& h = part->head;
        places.push_back(at);
        format::Blas b{};
        std::copy(h.root_min, h.root_min + 3, b.bounds_min);
        std::copy(h.root_max, h.root_max + 3, b.bounds_max);
        b.node_root = at.node_root;
        b.node_count = h.node_count;
        b.first_triangle = at.first_triangle;
        b.triangle_count = h.triangle_count;
        b.trace_root = at.trace_root;
        b.trace_node_count = h.trace_count;
        b.wide_root = wide ? at.wide_root : format::kNone;
        b.wide_node_count = wide ? h.wide_count : 0;
        b.depth = h.depth;
        blas.push_back(b);
        at.first_triangle += h.triangle_count;
        at.node_root += h.node_count;
        at.trace_root += h.trace_count;
        at.wide_root += h.wide_count;
    }
    return blas;
}

void rebase_bvh_nodes(uint8_t* nodes, size_t count, size_t first, const BlasPlace& at) {
    using format::BvhNode;
    for (size_t i = 0; i < count; ++i) {
        if (first + i == 1) continue; // node 1 stays the padding
        uint8_t* n = nodes + i * sizeof(BvhNode);
        const uint32_t base = load_u32(n, offsetof(BvhNode, count)) == 0 ? at.node_root : at.first_triangle;
        store_u32(n, offsetof(BvhNode, first), load_u32(n, offsetof(BvhNode, first)) + base);
    }
}

void rebase_trace_nodes(uint8_t* nodes, size_t count, const BlasPlace& at) {
    using format::TraceNode;
    for (size_t i = 0; i < count; ++i) {
        uint8_t* n = nodes + i * sizeof(TraceNode);
        for (size_t s = 0; s < 2; ++s) {
            const size_t child = offsetof(TraceNode, child) + s * sizeof(uint32_t);
            const uint32_t c = load_u32(n, child);
            if ((c & format::kTraceLeafBit) == 0) store_u32(n, child, c + at.trace_root);
            else if (load_u32(n, offsetof(TraceNode, count) + s * sizeof(uint32_t)) != 0)
                store_u32(n, child, c + at.first_triangle);
        }
    }
}

void rebase_wide_nodes(uint8_t* nodes, size_t count, const BlasPlace& at) {
    using format::WideBvhNode;
    for (size_t i = 0; i < count; ++i) {
        uint8_t* n = nodes + i * sizeof(WideBvhNode);
        const uint8_t imask = n[offsetof(WideBvhNode, imask)];
        if (imask != 0) store_u32(n, offsetof(WideBvhNode, child_base), load_u32(n, offsetof(WideBvhNode, child_base)) + at.wide_root);
        bool has_leaf = false;
        for (uint32_t s = 0; s < format::kWideBvhWidth; ++s)
            has_leaf |= n[offsetof(WideBvhNode, meta) + s] != 0 && (imask >> s & 1u) == 0;
        if (has_leaf)
            store_u32(n, offsetof(WideBvhNode, primitive_base),
                      load_u32(n, offsetof(WideBvhNode, primitive_base)) + at.first_triangle);
    }
}

format::SectionPiece bvh_nodes_piece(const BlasSections& s, const BlasPlace& at) {
    return rebased_piece(s, s.nodes, [at](uint8_t* p, size_t n, size_t first) { rebase_bvh_nodes(p, n, first, at); });
}

format::SectionPiece trace_nodes_piece(const BlasSections& s, const BlasPlace& at) {
    return rebased_piece(s, s.trace, [at](uint8_t* p, size_t n, size_t) { rebase_trace_nodes(p, n, at); });
}

format::SectionPiece wide_nodes_piece(const BlasSections& s, const BlasPlace& at) {
    return rebased_piece(s, s.wide, [at](uint8_t* p, size_t n, size_t) { rebase_wide_nodes(p, n, at); });
}

} // namespace kiln::compiler
