#include "compiler/instancing.h"

#include "compiler/compile_cache_blas.h"
#include "compiler/compile_cache_products.h"
#include "compiler/transform.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

namespace kiln::compiler {

namespace {

template <class T> uint64_t hash_vector(const std::vector<T>& v, uint64_t seed) {
    const uint64_t n = v.size();
    seed = content_hash(&n, sizeof(n), seed);
    return v.empty() ? seed : content_hash(v.data(), v.size() * sizeof(T), seed);
}

/// A run of triangles of one material.
struct MaterialRun {
    uint32_t material;
    size_t count;
    bool operator==(const MaterialRun&) const = default;
};

/// The material of every triangle of `source` in order (before degenerate ones are dropped), as
/// runs of one material (neighbouring runs differ): equal lists of runs are equal lists of
/// materials, and a mesh of one material is one run (no array of a material per triangle).
std::vector<MaterialRun> triangle_materials(const MeshSourceIR& source) {
    std::vector<MaterialRun> out;
    const auto add = [&](uint32_t material, size_t count) {
        if (count == 0) return;
        if (!out.empty() && out.back().material == material) out.back().count += count;
        else out.push_back({material, count});
    };
    for (const MeshPartIR& part : source.parts) {
        const size_t n = part.data->indices.size() / 3;
        if (part.data->materials.empty()) add(part.material, n);
        else
            for (size_t t = 0; t < n; ++t) add(part.data->materials[t], 1);
    }
    return out;
}

/// Decides Instance::material for the placements of one mesh: kNone where a placement's triangle
/// materials are the mesh's own, the one material where it has one for all; no instance where
/// neither. Each source's material list is computed once.
class MaterialMatcher {
  public:
    MaterialMatcher(const SceneIR& scene, uint32_t mesh_source)
        : scene_(scene), mesh_source_(mesh_source), mesh_(triangle_materials(scene.mesh_sources[mesh_source])),
          mesh_uniform_(uniform(mesh_)) {}

    bool match(const PlacementIR& p, uint32_t& material) {
        material = format::kNone;
        if (p.material != format::kNone) { // one material for all
            if (p.material != mesh_uniform_) material = p.material;
            return true;
        }
        if (p.source == mesh_source_) return true;
        auto it = cache_.find(p.source);
        if (it == cache_.end()) {
            const std::vector<MaterialRun> own = triangle_materials(scene_.mesh_sources[p.source]);
            it = cache_.emplace(p.source, own == mesh_ ? kSame : uniform(own)).first;
        }
        if (it->second == kSame) return true;
        material = it->second;
        return material != format::kNone;
    }

  private:
    static constexpr uint32_t kSame = format::kNone - 1;
    static uint32_t uniform(const std::vector<MaterialRun>& m) { return m.size() == 1 ? m[0].material : format::kNone; }
    const SceneIR& scene_;
    uint32_t mesh_source_;
    std::vector<MaterialRun> mesh_;
    uint32_t mesh_uniform_;
    std::map<uint32_t, uint32_t> cache_; ///< source -> kSame, its one material, or kNone (mixed)
};

AppendResult flatten(SceneIR& scene, PlacementIR& placement) {
    AppendResult total;
    MeshScratch scratch;
    placement.world_begin = scene.triangle_positions.size();
    for (const MeshPartIR& part : scene.mesh_sources[placement.source].parts) {
        const uint32_t material = placement.material != format::kNone ? placement.material : part.material;
        const AppendResult r = append_mesh(*part.data, placement.world_from_object, material, scratch, scene);
        total.triangles += r.triangles;
        total.dropped += r.dropped;
    }
    placement.world_end = scene.triangle_positions.size();
    placement.flattened = true;
    return total;
}

void mesh_bounds(const MeshIR& mesh, float lo[3], float hi[3]) {
    for (int k = 0; k < 3; ++k) {
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
    }
    for (const format::TrianglePositions& t : mesh.triangles.positions) {
        for (const float* p : {t.p0, t.p1, t.p2}) {
            for (int k = 0; k < 3; ++k) {
                lo[k] = std::min(lo[k], p[k]);
                hi[k] = std::max(hi[k], p[k]);
            }
        }
    }
}

/// The object-space triangles of `source` (identity placement, through the compile cache), how
/// many were degenerate and their bounds; with `blas` settings and a cache holding the mesh's
/// blas-sections entry, that entry instead (no rows built or read back).
Status build_mesh(CompileCache* cache, const BlasBuildSettings* blas, const MeshSourceIR& source, MeshIR& mesh) {
    mesh.name = source.name;
    mesh.hash = mesh_source_hash(source);
    if (cache != nullptr && blas != nullptr) {
        mesh.sections_key = blas_sections_key(source, mesh.hash, *blas);
        mesh.has_sections_key = true;
        mesh.sections = load_blas_sections(*cache, mesh.sections_key);
        if (mesh.sections != nullptr) {
            const BlasSectionsHead& h = mesh.sections->head;
            mesh.triangle_count = h.mesh_triangles;
            mesh.dropped = h.dropped;
            std::copy(h.mesh_min, h.mesh_min + 3, mesh.bounds_min);
            std::copy(h.mesh_max, h.mesh_max + 3, mesh.bounds_max);
            return Status::success();
        }
    }
    KILN_TRY(cached_object_space_triangles(cache, source, mesh.hash, mesh.triangles, mesh.dropped));
    mesh.triangle_count = static_cast<uint32_t>(mesh.triangles.positions.size());
    mesh_bounds(mesh, mesh.bounds_min, mesh.bounds_max);
    return Status::success();
}

bool all_finite(const float* v, int n) {
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i])) return false;
    return true;
}

/// The file's Instance for `placement` of mesh `blas` (object-space box lo, hi).
Status make_instance(const PlacementIR& placement, uint32_t blas, const float lo[3], const float hi[3],
                     uint32_t material, const std::string& name, format::Instance& out) {
    out = format::Instance{};
    const glm::mat4& m = placement.world_from_object;
    const float det = glm::determinant(glm::mat3(m));
    to_affine_3x4(m, out.world_from_object);
    to_affine_3x4(glm::inverse(m), out.object_from_world);
    // World bounds: the eight corners of the mesh's box, transformed.
    for (int k = 0; k < 3; ++k) {
        out.bounds_min[k] = INFINITY;
        out.bounds_max[k] = -INFINITY;
    }
    for (int c = 0; c < 8; ++c) {
        const glm::vec3 corner((c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1], (c & 4) ? hi[2] : lo[2]);
        const glm::vec3 w = glm::vec3(m * glm::vec4(corner, 1.0f));
        for (int k = 0; k < 3; ++k) {
            out.bounds_min[k] = std::min(out.bounds_min[k], w[k]);
            out.bounds_max[k] = std::max(out.bounds_max[k], w[k]);
        }
    }
    if (!(std::fabs(det) > 0.0f) || !std::isfinite(det) || !all_finite(out.world_from_object, 12) ||
        !all_finite(out.object_from_world, 12) || !all_finite(out.bounds_min, 3) || !all_finite(out.bounds_max, 3))
        return Status::error(name + ": the placement's transform is singular or overflows float (its inverse or "
                                    "world bounds are not finite)");
    out.blas = blas;
    out.flags = det < 0.0f ? format::kInstanceMirrored : 0u;
    out.material = material;
    out.object = placement.object;
    return Status::success();
}

} // namespace

uint64_t mesh_source_hash(const MeshSourceIR& source) {
    uint64_t h = source.parts.size();
    for (const MeshPartIR& part : source.parts) {
        const MeshData& d = *part.data;
        for (uint64_t v : {hash_vector(d.positions, h), hash_vector(d.indices, h), hash_vector(d.normals, h),
                           hash_vector(d.normal_indices, h), hash_vector(d.uvs, h), hash_vector(d.uv_indices, h),
                           hash_vector(d.tangents, h), hash_vector(d.colors, h), hash_vector(d.uvs1, h)})
            h = content_hash(&v, sizeof(v), h);
        const uint32_t flags[3] = {d.want_uv1 ? 1u : 0u, d.tangent_uv_set, d.want_tangents ? 1u : 0u};
        h = content_hash(flags, sizeof(flags), h);
    }
    return h;
}

uint32_t object_space_triangles(const MeshSourceIR& source, TriangleArrays& out) {
    MeshScratch scratch;
    uint32_t dropped = 0;
    for (const MeshPartIR& part : source.parts)
        dropped += append_mesh(*part.data, glm::mat4(1.0f), part.material, scratch, mesh_triangles(out)).dropped;
    return dropped;
}

uint32_t find_mesh_source(const SceneIR& scene, const std::string& key) {
    for (size_t i = 0; i < scene.mesh_sources.size(); ++i)
        if (scene.mesh_sources[i].key == key) return static_cast<uint32_t>(i);
    return format::kNone;
}

uint32_t add_mesh_source(SceneIR& scene, MeshSourceIR source) {
    scene.mesh_sources.push_back(std::move(source));
    return static_cast<uint32_t>(scene.mesh_sources.size() - 1);
}

PlaceResult place_mesh_source(SceneIR& scene, uint32_t source, const glm::mat4& world_from_object, uint32_t object,
                              uint32_t material) {
    PlacementIR placement;
    placement.material = material;
    placement.source = source;
    placement.world_from_object = world_from_object;
    placement.object = object;
    PlaceResult result;
    MeshSourceIR& src = scene.mesh_sources[source];
    if (scene.instancing) {
        // Nothing is flattened before resolve_instancing knows what is instanced.
        result.deferred = true;
        placement.first = src.placement_count == 0;
        placement.world_begin = scene.triangle_positions.size();
        if (placement.first) {
            placement.keeps_triangles = std::any_of(src.parts.begin(), src.parts.end(), [&](const MeshPartIR& part) {
                return keeps_a_triangle(*part.data, world_from_object);
            });
            result.empty = !placement.keeps_triangles;
        }
    } else {
        result.appended = flatten(scene, placement);
        result.empty = result.appended.triangles == 0;
    }
    ++src.placement_count;
    scene.placements.push_back(placement);
    return result;
}

bool has_world_triangles(const SceneIR& scene) {
    return !scene.triangle_positions.empty() ||
           std::any_of(scene.placements.begin(), scene.placements.end(),
                       [](const PlacementIR& p) { return p.first && p.keeps_triangles; });
}

namespace {

struct Group {
    uint32_t mesh_source;
    std::vector<uint32_t> placements;
};

/// The placements grouped by their mesh's content hash, in order of first placement (none with
/// instancing off).
std::vector<Group> group_placements(const SceneIR& scene) {
    std::vector<Group> groups;
    if (!scene.instancing) return groups;
    std::map<uint64_t, size_t> group_of_hash;
    std::vector<uint64_t> hash_of_source(scene.mesh_sources.size(), 0);
    std::vector<bool> hashed(scene.mesh_sources.size(), false);
    // Sources sharing their parts' data (glTF meshes naming the same accessors) hash the same:
    // each list of parts is hashed once.
    std::map<std::vector<const MeshData*>, uint64_t> hash_of_parts;
    for (uint32_t p = 0; p < scene.placements.size(); ++p) {
        const uint32_t s = scene.placements[p].source;
        if (!hashed[s]) {
            std::vector<const MeshData*> parts;
            for (const MeshPartIR& part : scene.mesh_sources[s].parts) parts.push_back(part.data.get());
            const auto [known, fresh] = hash_of_parts.emplace(std::move(parts), 0);
            if (fresh) known->second = mesh_source_hash(scene.mesh_sources[s]);
            hash_of_source[s] = known->second;
        }
        hashed[s] = true;
        const auto [it, fresh] = group_of_hash.emplace(hash_of_source[s], groups.size());
        if (fresh) groups.push_back({s, {}});
        groups[it->second].placements.push_back(p);
    }
    return groups;
}

/// Appends rows [a, b) of the optional array `from` (empty, or parallel to the triangles it came
/// with) to `to`, which holds rows for `to_size` triangles or is empty: append_mesh's rule, once
/// any triangle has a row every triangle gets one (`fill` where it had none).
template <class T>
void copy_optional_rows(const std::vector<T>& from, size_t a, size_t b, std::vector<T>& to, size_t to_size,
                        const T& fill) {
    if (from.empty() && to.empty()) return;
    to.resize(to_size, fill);
    if (from.empty()) {
        to.resize(to_size + (b - a), fill);
        return;
    }
    to.insert(to.end(), from.begin() + static_cast<std::ptrdiff_t>(a), from.begin() + static_cast<std::ptrdiff_t>(b));
}

/// Appends world triangles [a, b) of `from` to the scene's world arrays.
void copy_world_range(const TriangleArrays& from, size_t a, size_t b, SceneIR& scene) {
    if (a == b) return;
    const size_t n = scene.triangle_positions.size();
    copy_optional_rows(from.tangents, a, b, scene.triangle_tangents, n, format::TriangleTangents{});
    copy_optional_rows(from.colors, a, b, scene.triangle_colors, n, white_triangle());
    copy_optional_rows(from.uv1, a, b, scene.triangle_uv1, n, format::TriangleUvSet1{});
    const auto first = static_cast<std::ptrdiff_t>(a), last = static_cast<std::ptrdiff_t>(b);
    scene.triangle_positions.insert(scene.triangle_positions.end(), from.positions.begin() + first,
                                    from.positions.begin() + last);
    scene.triangle_attributes.insert(scene.triangle_attributes.end(), from.attributes.begin() + first,
                                     from.attributes.begin() + last);
}

/// Flattens `placement` into the world triangles and sets its object's counts.
void flatten_object(SceneIR& scene, PlacementIR& placement) {
    const AppendResult r = flatten(scene, placement);
    ObjectIR& object = scene.objects[placement.object];
    object.triangle_count = r.triangles;
    object.dropped_triangles = r.dropped;
}

/// Flattens the first placements that stay world triangles (`slotted`, in placement order) each
/// into its slot among the triangles appended directly, where flattening it on import would
/// have put it: the world arrays come out as before placement was deferred.
void flatten_into_slots(SceneIR& scene, const std::vector<uint32_t>& slotted) {
    if (slotted.empty()) return;
    TriangleArrays direct;
    std::swap(direct.positions, scene.triangle_positions);
    std::swap(direct.attributes, scene.triangle_attributes);
    std::swap(direct.tangents, scene.triangle_tangents);
    std::swap(direct.colors, scene.triangle_colors);
    std::swap(direct.uv1, scene.triangle_uv1);
    size_t bound = direct.positions.size(); // at most this many triangles: one reserve
    for (uint32_t p : slotted)
        for (const MeshPartIR& part : scene.mesh_sources[scene.placements[p].source].parts)
            bound += part.data->indices.size() / 3;
    scene.triangle_positions.reserve(bound);
    scene.triangle_attributes.reserve(bound);
    size_t copied = 0;
    for (uint32_t p : slotted) {
        PlacementIR& placement = scene.placements[p];
        copy_world_range(direct, copied, placement.world_begin, scene);
        copied = placement.world_begin;
        flatten_object(scene, placement);
    }
    copy_world_range(direct, copied, direct.positions.size(), scene);
}

} // namespace

Status resolve_instancing(SceneIR& scene, const BlasBuildSettings* blas_settings) {
    const std::vector<Group> groups = group_placements(scene);
    std::vector<bool> instanced(scene.placements.size(), false);
    std::vector<uint32_t> flatten_last; // later placements that stay world triangles, in group order
    for (const Group& g : groups) {
        if (g.placements.size() < 2) continue;
        const MeshSourceIR& mesh_source = scene.mesh_sources[g.mesh_source];
        MeshIR mesh;
        KILN_TRY(build_mesh(scene.cache, blas_settings, mesh_source, mesh));
        const uint32_t triangles = mesh.triangle_count, dropped = mesh.dropped;
        const uint32_t blas = static_cast<uint32_t>(scene.meshes.size());
        const float* lo = mesh.bounds_min;
        const float* hi = mesh.bounds_max;
        bool used = false;
        MaterialMatcher materials(scene, g.mesh_source);
        for (uint32_t p : g.placements) {
            PlacementIR& placement = scene.placements[p];
            uint32_t material = format::kNone;
            const bool same_materials = materials.match(placement, material);
            ObjectIR& object = scene.objects[placement.object];
            if (triangles == 0 || !same_materials) { // stays (or becomes) world triangles
                if (!placement.first) flatten_last.push_back(p);
                continue;
            }
            format::Instance instance;
            KILN_TRY(make_instance(placement, blas, lo, hi, material, object.name, instance));
            scene.instances.push_back(instance);
            object.triangle_count = triangles;
            object.dropped_triangles = dropped;
            instanced[p] = true;
            used = true;
        }
        if (used) scene.meshes.push_back(std::move(mesh));
    }
    std::vector<uint32_t> slotted;
    for (uint32_t p = 0; p < scene.placements.size(); ++p)
        if (scene.placements[p].first && !instanced[p]) slotted.push_back(p);
    flatten_into_slots(scene, slotted);
    for (uint32_t p : flatten_last) flatten_object(scene, scene.placements[p]);
    scene.mesh_sources.clear();
    scene.placements.clear();
    return Status::success();
}

} // namespace kiln::compiler
