/// \file
/// import_mesh dispatch and the shared world-space triangle writer of the mesh importers.

#include "compiler/instancing.h"
#include "compiler/mesh_builder.h"
#include "compiler/mesh_tangents.h"
#include "compiler/mesh_import.h"
#include "compiler/transform.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

namespace kiln::compiler {

namespace {

constexpr const char* kDefaultDiffuseName = "kiln/default_diffuse";

bool finite3(const glm::vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

/// Attribute values go into the file, which must stay valid: a non-finite input reads as 0.
float finite_or_zero(float v) { return std::isfinite(v) ? v : 0.0f; }

/// Unit vector of v, or `fallback` when v is zero or not finite.
glm::vec3 normalize_or(const glm::vec3& v, const glm::vec3& fallback) {
    const float len2 = glm::dot(v, v);
    if (!(len2 > 0.0f) || !std::isfinite(len2)) return fallback;
    return v / std::sqrt(len2);
}

/// Angle between unit-less edge vectors a and b (radians), robust for small angles.
float angle_between(const glm::vec3& a, const glm::vec3& b) {
    return std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
}

/// Angle-weighted vertex normals of the mesh at `positions` (its own winding, outward).
void compute_vertex_normals(const std::vector<glm::vec3>& positions, const std::vector<uint32_t>& indices,
                            std::vector<glm::vec3>& normals) {
    normals.assign(positions.size(), glm::vec3(0.0f));
    const size_t tris = indices.size() / 3;
    for (size_t t = 0; t < tris; ++t) {
        const uint32_t i0 = indices[3 * t], i1 = indices[3 * t + 1], i2 = indices[3 * t + 2];
        const glm::vec3 &a = positions[i0], &b = positions[i1], &c = positions[i2];
        const glm::vec3 n = glm::cross(b - a, c - a);
        const float len2 = glm::dot(n, n);
        if (!(len2 > 0.0f) || !std::isfinite(len2)) continue;
        const glm::vec3 un = n / std::sqrt(len2);
        normals[i0] += un * angle_between(b - a, c - a);
        normals[i1] += un * angle_between(c - b, a - b);
        normals[i2] += un * angle_between(a - c, b - c);
    }
}

} // namespace

format::Material make_material(format::MaterialType type, const glm::vec3& base_color) {
    format::Material m{};
    m.type = static_cast<uint32_t>(type);
    m.base_color[0] = base_color.x;
    m.base_color[1] = base_color.y;
    m.base_color[2] = base_color.z;
    m.ior = 1.5f;
    m.roughness = 0.0f;
    m.metallic = 0.0f;
    m.reflection_odds = -1.0f;
    m.transmission = 0.0f;
    m.base_color_texture = format::kNone;
    m.metal_rough_texture = format::kNone;
    m.normal_texture = format::kNone;
    m.emission_texture = format::kNone;
    m.alpha_mode = static_cast<uint32_t>(format::AlphaMode::Opaque);
    m.base_alpha = 1.0f;
    m.normal_scale = 1.0f;
    m.alpha_cutoff = 0.0f;
    return m;
}

uint32_t default_diffuse_material(SceneIR& out) {
    for (size_t i = 0; i < out.materials.size(); ++i)
        if (out.materials[i].name == kDefaultDiffuseName) return static_cast<uint32_t>(i);
    MaterialIR m;
    m.name = kDefaultDiffuseName;
    m.material = make_material(format::MaterialType::Diffuse, glm::vec3(0.8f));
    out.materials.push_back(m);
    return static_cast<uint32_t>(out.materials.size() - 1);
}

std::string file_name_of(const std::string& path) {
    return std::filesystem::path(path).filename().string();
}

std::string mesh_object_name(const std::string& path, const std::string& object_name, const std::string& part,
                             bool single) {
    if (object_name.empty()) return file_name_of(path) + "#" + part;
    if (single) return object_name;
    return object_name + "#" + part;
}

namespace {

enum class TangentSource { None, Given, Generated };

/// World-space per-vertex tangent data of `mesh` into `scratch`: the given tangents transformed
/// (signs kept, flipped by a mirroring transform), or angle-weighted tangent and bitangent sums
/// when tangents are wanted but missing.
TangentSource world_tangents(const MeshData& mesh, const glm::mat3& linear, bool flip,
                             const std::vector<glm::vec2>* vertex_uvs, MeshScratch& scratch) {
    if (!mesh.tangents.empty()) {
        scratch.world_tangents.resize(mesh.tangents.size());
        scratch.tangent_signs.resize(mesh.tangents.size());
        for (size_t i = 0; i < mesh.tangents.size(); ++i) {
            const glm::vec4& t = mesh.tangents[i];
            scratch.world_tangents[i] = linear * glm::vec3(t);
            // A mirroring transform flips the handedness of cross(normal, tangent).
            scratch.tangent_signs[i] = (t.w < 0.0f ? -1.0f : 1.0f) * (flip ? -1.0f : 1.0f);
        }
        return TangentSource::Given;
    }
    if (!mesh.want_tangents || vertex_uvs == nullptr) return TangentSource::None;
    // Summed over the object-space mesh and then transformed, so a mesh gets the same frames
    // flattened as placed by an instance (whose triangles stay in object space).
    TangentSums sums;
    accumulate_tangents(mesh.positions, *vertex_uvs, mesh.indices, sums);
    for (glm::vec3& t : sums.tangent) t = linear * t;
    for (glm::vec3& b : sums.bitangent) b = linear * b;
    scratch.world_tangents = std::move(sums.tangent);
    scratch.world_bitangents = std::move(sums.bitangent);
    return TangentSource::Generated;
}

/// The tangent row of vertex `v` at a corner with unit normal `n`.
glm::vec4 corner_tangent(TangentSource source, const MeshScratch& scratch, uint32_t v, const glm::vec3& n) {
    if (source == TangentSource::None) return glm::vec4(0.0f);
    const glm::vec3 t = scratch.world_tangents[v];
    const glm::vec3 b =
        source == TangentSource::Given ? glm::cross(n, t) * scratch.tangent_signs[v] : scratch.world_bitangents[v];
    return finish_tangent(t, b, n);
}

/// The input corners of triangle `t` in output order: a mirroring transform flips the winding.
void output_corners(const MeshData& mesh, size_t t, bool flip, uint32_t vi[3]) {
    const size_t order[3] = {0, flip ? size_t{2} : size_t{1}, flip ? size_t{1} : size_t{2}};
    for (int k = 0; k < 3; ++k) vi[k] = mesh.indices[3 * t + order[k]];
}

/// Whether append_mesh keeps the triangle a, b, c (finite corners, non-zero finite area); `cr` is
/// its unnormalised face normal.
bool keeps_triangle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c, glm::vec3& cr) {
    cr = glm::cross(b - a, c - a);
    const float area2 = glm::dot(cr, cr);
    return finite3(a) && finite3(b) && finite3(c) && area2 > 0.0f && std::isfinite(area2);
}

} // namespace

format::TriangleColors white_triangle() {
    format::TriangleColors c{};
    float* rows[3] = {c.c0, c.c1, c.c2};
    for (float* r : rows) std::fill(r, r + 4, 1.0f);
    return c;
}

bool keeps_a_triangle(const MeshData& mesh, const glm::mat4& world_from_object) {
    const bool flip = glm::determinant(glm::mat3(world_from_object)) < 0.0f;
    glm::vec3 cr;
    for (size_t t = 0; t < mesh.indices.size() / 3; ++t) {
        uint32_t vi[3];
        output_corners(mesh, t, flip, vi);
        glm::vec3 w[3];
        for (int k = 0; k < 3; ++k) w[k] = glm::vec3(world_from_object * glm::vec4(mesh.positions[vi[k]], 1.0f));
        if (keeps_triangle(w[0], w[1], w[2], cr)) return true;
    }
    return false;
}

AppendResult append_mesh(const MeshData& mesh, const glm::mat4& world_from_object, uint32_t material,
                         MeshScratch& scratch, SceneIR& out) {
    return append_mesh(mesh, world_from_object, material, scratch, world_triangles(out));
}

AppendResult append_mesh(const MeshData& mesh, const glm::mat4& world_from_object, uint32_t material,
                         MeshScratch& scratch, TriangleSink out) {
    AppendResult result;
    const size_t tris = mesh.indices.size() / 3;
    if (tris == 0) return result;

    std::vector<glm::vec3>& wp = scratch.world_positions;
    wp.resize(mesh.positions.size());
    for (size_t i = 0; i < mesh.positions.size(); ++i)
        wp[i] = glm::vec3(world_from_object * glm::vec4(mesh.positions[i], 1.0f));

    const glm::mat3 linear(world_from_object);
    const bool flip = glm::determinant(linear) < 0.0f;
    const glm::mat3 nmat = normal_matrix(world_from_object);

    const bool vertex_normals = !mesh.normals.empty() && mesh.normal_indices.empty();
    bool need_computed = mesh.normals.empty();
    if (!need_computed && !mesh.normal_indices.empty())
        need_computed = std::find(mesh.normal_indices.begin(), mesh.normal_indices.end(), format::kNone) !=
                        mesh.normal_indices.end();
    // Computed on the object-space mesh and transformed like given normals: the same normals
    // flattened as placed by an instance, whatever the scale.
    if (need_computed) {
        compute_vertex_normals(mesh.positions, mesh.indices, scratch.computed_normals);
        for (glm::vec3& n : scratch.computed_normals) n = nmat * n;
    }

    const bool has_uvs = !mesh.uvs.empty();
    const bool vertex_uvs = has_uvs && mesh.uv_indices.empty();
    // Generated tangents need per-vertex uvs of the set the normal texture reads.
    const bool tangent_set1 = mesh.tangent_uv_set == 1;
    const bool set1_vertex_uvs = !mesh.uvs1.empty() && mesh.uvs1.size() == mesh.positions.size();
    const std::vector<glm::vec2>* tangent_uvs =
        tangent_set1 ? (set1_vertex_uvs ? &mesh.uvs1 : nullptr) : (vertex_uvs ? &mesh.uvs : nullptr);
    const TangentSource tangents = world_tangents(mesh, linear, flip, tangent_uvs, scratch);
    // Once any triangle has a tangent frame (a colour), every triangle gets a row, earlier ones included.
    const bool keep_tangents = tangents != TangentSource::None || !out.tangents.empty();
    const bool keep_colors = !mesh.colors.empty() || !out.colors.empty();
    const bool keep_uv1 = mesh.want_uv1 || !out.uv1.empty();
    if (keep_tangents) out.tangents.resize(out.positions.size(), format::TriangleTangents{});
    if (keep_colors) out.colors.resize(out.positions.size(), white_triangle());
    if (keep_uv1) out.uv1.resize(out.positions.size(), format::TriangleUvSet1{});

    // Grow geometrically: an exact reserve per batch would copy everything for every primitive.
    const size_t needed = out.positions.size() + tris;
    if (needed > out.positions.capacity()) {
        const size_t cap = std::max(needed, 2 * out.positions.capacity());
        out.positions.reserve(cap);
        out.attributes.reserve(cap);
    }

    for (size_t t = 0; t < tris; ++t) {
        // Corner order after the winding flip: k-th output corner reads input corner order[k].
        const size_t order[3] = {0, flip ? size_t{2} : size_t{1}, flip ? size_t{1} : size_t{2}};
        uint32_t vi[3];
        output_corners(mesh, t, flip, vi);
        glm::vec3 cr;
        if (!keeps_triangle(wp[vi[0]], wp[vi[1]], wp[vi[2]], cr)) {
            ++result.dropped;
            continue;
        }
        const glm::vec3 face_n = cr / std::sqrt(glm::dot(cr, cr));

        format::TrianglePositions tp{};
        format::TriangleAttributes ta{};
        float* ps[3] = {tp.p0, tp.p1, tp.p2};
        float* ns[3] = {ta.n0, ta.n1, ta.n2};
        float* us[3] = {ta.uv0, ta.uv1, ta.uv2};
        for (int k = 0; k < 3; ++k) {
            const glm::vec3& p = wp[vi[k]];
            ps[k][0] = p.x;
            ps[k][1] = p.y;
            ps[k][2] = p.z;

            const size_t corner = 3 * t + order[k];
            glm::vec3 n(0.0f);
            bool have = false;
            if (vertex_normals) {
                n = nmat * mesh.normals[vi[k]];
                have = true;
            } else if (!mesh.normals.empty()) {
                const uint32_t ni = mesh.normal_indices[corner];
                if (ni != format::kNone) {
                    n = nmat * mesh.normals[ni];
                    have = true;
                }
            }
            glm::vec3 fallback = face_n;
            if (need_computed) fallback = normalize_or(scratch.computed_normals[vi[k]], face_n);
            n = have ? normalize_or(n, fallback) : fallback;
            ns[k][0] = n.x;
            ns[k][1] = n.y;
            ns[k][2] = n.z;

            glm::vec2 uv(0.0f);
            if (vertex_uvs) {
                uv = mesh.uvs[vi[k]];
            } else if (has_uvs) {
                const uint32_t ui = mesh.uv_indices[corner];
                if (ui != format::kNone) uv = mesh.uvs[ui];
            }
            us[k][0] = finite_or_zero(uv.x);
            us[k][1] = finite_or_zero(uv.y);
        }
        ta.material = mesh.materials.empty() ? material : mesh.materials[t];
        if (keep_tangents) {
            format::TriangleTangents tt{};
            float* rows[3] = {tt.t0, tt.t1, tt.t2};
            for (int k = 0; k < 3; ++k) {
                const glm::vec4 f = corner_tangent(tangents, scratch, vi[k], glm::vec3(ns[k][0], ns[k][1], ns[k][2]));
                for (int j = 0; j < 4; ++j) rows[k][j] = f[j];
            }
            out.tangents.push_back(tt);
        }
        if (keep_colors) {
            format::TriangleColors tc = white_triangle();
            float* rows[3] = {tc.c0, tc.c1, tc.c2};
            for (int k = 0; !mesh.colors.empty() && k < 3; ++k) {
                for (int j = 0; j < 4; ++j) rows[k][j] = std::clamp(finite_or_zero(mesh.colors[vi[k]][j]), 0.0f, 1.0f);
            }
            out.colors.push_back(tc);
        }
        if (keep_uv1) {
            format::TriangleUvSet1 t1{};
            float* rows[3] = {t1.uv0, t1.uv1, t1.uv2};
            for (int k = 0; set1_vertex_uvs && k < 3; ++k) {
                const glm::vec2 uv = mesh.uvs1[vi[k]];
                rows[k][0] = finite_or_zero(uv.x);
                rows[k][1] = finite_or_zero(uv.y);
            }
            out.uv1.push_back(t1);
        }
        out.positions.push_back(tp);
        out.attributes.push_back(ta);
        ++result.triangles;
    }
    return result;
}

MeshFormat mesh_format_from_path(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".gltf" || ext == ".glb") return MeshFormat::Gltf;
    if (ext == ".obj") return MeshFormat::Obj;
    if (ext == ".ply") return MeshFormat::Ply;
    return MeshFormat::Unknown;
}

std::string file_mesh_key(const std::string& path, uint32_t material_override) {
    // A PLY file's parse does not depend on the material (its one material is applied when
    // placed); an OBJ's does (its .mtl materials are read only without an override).
    if (mesh_format_from_path(path) == MeshFormat::Ply) return "ply:" + path;
    return "obj:" + path + "|" + std::to_string(material_override);
}

uint32_t add_file_mesh_source(const std::string& path, uint32_t material_override, const std::string& part,
                              uint32_t material, MeshData&& md, SceneIR& out) {
    MeshSourceIR source;
    source.key = file_mesh_key(path, material_override);
    source.name = path;
    source.part_name = part;
    source.object_material = material_override == format::kNone ? material : material_override;
    source.parts.push_back({std::make_shared<const MeshData>(std::move(md)), material});
    return add_mesh_source(out, std::move(source));
}

void place_file_mesh(uint32_t source, const glm::mat4& world_from_object, const std::string& path,
                     const std::string& object_name, const char* format_name, SceneIR& out, uint32_t material) {
    const std::string part = out.mesh_sources[source].part_name;
    const PlaceResult placed =
        place_mesh_source(out, source, world_from_object, static_cast<uint32_t>(out.objects.size()), material);
    if (material == format::kNone) material = out.mesh_sources[source].object_material;
    // A deferred placement's counts are zero until resolve_instancing sets them.
    add_file_object(path, object_name, part, material, placed.appended, format_name, out, placed.empty);
}

void add_file_object(const std::string& path, const std::string& object_name, const std::string& part,
                     uint32_t material, const AppendResult& result, const char* format_name, SceneIR& out,
                     bool empty) {
    ObjectIR obj;
    obj.kind = format::ObjectKind::Mesh;
    obj.name = mesh_object_name(path, object_name, part, true);
    obj.source_file = path;
    obj.material = material;
    obj.triangle_count = result.triangles;
    obj.dropped_triangles = result.dropped;
    out.objects.push_back(obj);
    if (empty) out.warnings.push_back(path + ": " + format_name + " file has no non-degenerate triangles");
}

Status import_mesh(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                   const std::string& object_name, SceneIR& out, GltfNodes nodes) {
    if (material_override != format::kNone && material_override >= out.materials.size())
        return Status::error(path + ": material override " + std::to_string(material_override) +
                             " is not a material index (" + std::to_string(out.materials.size()) +
                             " materials)");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        return Status::error(path + ": mesh file not found or not a regular file");
    const MeshFormat format = mesh_format_from_path(path);
    if (format == MeshFormat::Obj || format == MeshFormat::Ply) {
        // Read once per (file, material): a file named again is placed from the parsed mesh.
        const uint32_t source = find_mesh_source(out, file_mesh_key(path, material_override));
        if (source != format::kNone) {
            if (format == MeshFormat::Obj) {
                place_file_mesh(source, world_from_object, path, object_name, "OBJ", out);
            } else {
                const uint32_t material =
                    material_override != format::kNone ? material_override : default_diffuse_material(out);
                place_file_mesh(source, world_from_object, path, object_name, "PLY", out, material);
            }
            return Status::success();
        }
    }
    switch (format) {
    case MeshFormat::Gltf:
        return import_gltf(path, world_from_object, material_override, object_name, out, nodes);
    case MeshFormat::Obj:
        return import_obj(path, world_from_object, material_override, object_name, out);
    case MeshFormat::Ply:
        return import_ply(path, world_from_object, material_override, object_name, out);
    case MeshFormat::Unknown:
        break;
    }
    return Status::error(path + ": unknown mesh format (expected .gltf, .glb, .obj or .ply)");
}

} // namespace kiln::compiler
