/// \file
/// Course-dialect JSON scenes: Materials, Camera, Objects, GLTF, EnvironmentMap.

#include "compiler/scene_json.h"

#include "compiler/compile_cache_products.h"
#include "compiler/environment_import.h"
#include "compiler/instancing.h"
#include "compiler/json_reader.h"
#include "compiler/mesh_builder.h"
#include "compiler/mesh_import.h"
#include "compiler/scene_materials.h"
#include "compiler/scene_paths.h"
#include "compiler/transform.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace kiln::compiler {

namespace {

/// True when all `n` floats at `v` are finite.
bool all_finite(const float* v, int n) {
    for (int i = 0; i < n; ++i)
        if (!std::isfinite(v[i])) return false;
    return true;
}

using json::child_pointer;
using json::Context;
using json::iequals;
using json::Json;
using json::ObjectReader;

/// "file:line:column: message" for a byte offset (0-based) into `text`. Columns count bytes; a UTF-8
/// byte order mark does not count.
std::string text_location(const std::string& file, const std::string& text, size_t offset) {
    offset = std::min(offset, text.size());
    size_t line = 1, line_start = 0;
    for (size_t i = 0; i < offset; ++i)
        if (text[i] == '\n') {
            ++line;
            line_start = i + 1;
        }
    size_t column = offset - line_start + 1;
    if (line == 1 && text.compare(0, 3, "\xEF\xBB\xBF") == 0 && column > 3) column -= 3;
    return file + ":" + std::to_string(line) + ":" + std::to_string(column);
}

/// nlohmann's message without its "[json.exception...] parse error at line L, column C: " prefix.
std::string strip_nlohmann_prefix(const std::string& what) {
    const size_t col = what.find("column ");
    if (col != std::string::npos) {
        const size_t colon = what.find(": ", col);
        if (colon != std::string::npos) return what.substr(colon + 2);
    }
    const size_t bracket = what.find("] ");
    return bracket != std::string::npos ? what.substr(bracket + 2) : what;
}

/// Parser state for duplicate-key detection: the path to the value being parsed.
struct DuplicateTracker {
    struct Frame {
        bool array = false;
        size_t index = 0;
        std::string key;
        std::vector<std::string> keys;
    };
    std::vector<Frame> frames;
    std::string duplicate_pointer; ///< set at the first duplicate key

    std::string pointer_to_top_key() const {
        std::string p;
        for (const Frame& f : frames) p = f.array ? child_pointer(p, f.index) : child_pointer(p, f.key);
        return p;
    }
    void element_done() {
        if (!frames.empty() && frames.back().array) ++frames.back().index;
    }
};

Status parse_json(const std::string& text, const std::string& file, Json& out) {
    DuplicateTracker dups;
    auto callback = [&dups](int, Json::parse_event_t event, Json& parsed) {
        switch (event) {
        case Json::parse_event_t::object_start: dups.frames.push_back({}); break;
        case Json::parse_event_t::array_start: dups.frames.push_back({true, 0, {}, {}}); break;
        case Json::parse_event_t::key: {
            DuplicateTracker::Frame& f = dups.frames.back();
            f.key = parsed.get<std::string>();
            if (dups.duplicate_pointer.empty() && std::find(f.keys.begin(), f.keys.end(), f.key) != f.keys.end())
                dups.duplicate_pointer = dups.pointer_to_top_key();
            f.keys.push_back(f.key);
            break;
        }
        case Json::parse_event_t::object_end:
        case Json::parse_event_t::array_end:
            if (!dups.frames.empty()) dups.frames.pop_back();
            dups.element_done();
            break;
        case Json::parse_event_t::value: dups.element_done(); break;
        }
        return true;
    };
    try {
        out = Json::parse(text, callback);
    } catch (const nlohmann::json::parse_error& e) {
        return Status::error(text_location(file, text, e.byte == 0 ? 0 : e.byte - 1) + ": " +
                             strip_nlohmann_prefix(e.what()));
    } catch (const nlohmann::json::exception& e) {
        // e.g. out_of_range.406 "number overflow parsing '1e999'": locate the literal in the text.
        const std::string msg = strip_nlohmann_prefix(e.what());
        const size_t q = msg.find('\'');
        const size_t q2 = q == std::string::npos ? q : msg.find('\'', q + 1);
        const size_t at = q2 == std::string::npos ? std::string::npos : text.find(msg.substr(q + 1, q2 - q - 1));
        if (at != std::string::npos) return Status::error(text_location(file, text, at) + ": " + msg);
        return Status::error(file + ": " + msg);
    }
    if (!dups.duplicate_pointer.empty())
        return Status::error(file + ": " + dups.duplicate_pointer + ": duplicate key (JSON keys must be unique)");
    return Status::success();
}

/// A mesh object: its file, its material override and how a glTF is placed.
struct MeshRequest {
    const char* kind;         ///< "Objects" or "GLTF" (the seed's list places glTF meshes its way)
    std::string object_name;
    MeshFormat required = MeshFormat::Unknown;
};

/// Where an object (or one entry of its INSTANCES list) goes.
struct ObjectPlacement {
    std::string name;     ///< "Objects/3", or "Objects/3/INSTANCES/k"
    glm::mat4 world_from_object;
    uint32_t material;
};

struct Loader {
    Context ctx;
    SceneIR& out;
    const SceneLoadOptions& options;
    AssetSearch search;
    std::map<std::string, uint32_t> material_ids;
    /// The top-level "Meshes" table: name -> (path as written, its JSON pointer).
    std::map<std::string, std::pair<std::string, std::string>> mesh_table;

    Status materials(const Json& v, const std::string& ptr);
    Status camera(const Json& v, const std::string& ptr);
    Status transform(ObjectReader& r, glm::mat4& m);
    Status placements(ObjectReader& r, const std::string& name, const glm::mat4& m, uint32_t material,
                      std::vector<ObjectPlacement>& out);
    Status meshes(const Json& v, const std::string& ptr);
    Status mesh_path(ObjectReader& r, const MeshRequest& req, std::string& path, std::string& path_p);
    Status mesh(ObjectReader& r, const MeshRequest& req);
    Status object_material(ObjectReader& r, const std::string& name, bool required, uint32_t& material);
    Status objects(const Json& v, const std::string& ptr);
    Status analytic(ObjectReader& r, const std::string& op, const std::string& name, format::AnalyticType shape,
                    uint32_t material);
    Status add_analytic(const std::string& op, const ObjectPlacement& at, format::AnalyticType shape);
    Status unit_square(ObjectReader& r, const std::string& name, bool xz_plane, uint32_t material);
    Status add_square(const MeshData& md, const glm::mat4& m, const std::string& name, const std::string& ptr,
                      uint32_t material);
    Status lights(const Json& v, const std::string& ptr);
    Status light(const Json& v, const std::string& ptr, const std::string& name);
    Status gltf_list(const Json& v, const std::string& ptr);
    Status environment(const Json& v, const std::string& ptr);
    Status resolve(const std::string& written, const std::string& ptr, const char* what,
                   const std::vector<std::string>& extensions, std::string& path);
};

Status Loader::materials(const Json& v, const std::string& ptr) {
    if (!v.is_object()) return ctx.error(ptr, "expected an object of named materials, got " + json::type_name(v));
    for (auto it = v.begin(); it != v.end(); ++it) {
        MaterialIR ir;
        ir.name = it.key();
        KILN_TRY(read_course_material(ctx, it.value(), child_pointer(ptr, it.key()), options.lenient, ir.material));
        material_ids[ir.name] = static_cast<uint32_t>(out.materials.size());
        out.materials.push_back(ir);
    }
    return Status::success();
}

Status Loader::resolve(const std::string& written, const std::string& ptr, const char* what,
                       const std::vector<std::string>& extensions, std::string& path) {
    FoundAsset found;
    if (!find_asset(search, written, extensions, found))
        return ctx.error(ptr, std::string(what) + " '" + written + "' " + describe_missing_asset(search, written));
    if (!found.note.empty()) ctx.warn(ptr, found.note);
    path = found.path;
    return Status::success();
}

Status Loader::camera(const Json& v, const std::string& ptr) {
    if (!v.is_object()) return ctx.error(ptr, "expected a camera object, got " + json::type_name(v));
    ObjectReader r(ctx, v, ptr);
    format::SceneSettings& s = out.settings;
    const Json* f;
    std::string p;
    KILN_TRY(r.require({"RES"}, f, p));
    if (!f->is_array() || f->size() != 2) return ctx.error(p, "expected [width, height], got " + json::type_name(*f));
    KILN_TRY(json::read_positive_int(ctx, (*f)[0], child_pointer(p, 0), 65536, s.width));
    KILN_TRY(json::read_positive_int(ctx, (*f)[1], child_pointer(p, 1), 65536, s.height));
    KILN_TRY(r.require({"FOVY"}, f, p));
    KILN_TRY(json::read_float(ctx, *f, p, s.fovy_degrees));
    if (!(s.fovy_degrees > 0.0f && s.fovy_degrees < 90.0f))
        return ctx.error(p, "FOVY (degrees, half-angle) must be in (0, 90), got " + f->dump());
    KILN_TRY(r.require({"ITERATIONS"}, f, p));
    KILN_TRY(json::read_positive_int(ctx, *f, p, 0x7fffffffu, s.samples_per_pixel));
    KILN_TRY(r.require({"DEPTH"}, f, p));
    KILN_TRY(json::read_positive_int(ctx, *f, p, 0x7fffffffu, s.max_depth));
    KILN_TRY(r.find({"FILE"}, f, p));
    if (f) KILN_TRY(json::read_string(ctx, *f, p, out.output_name));
    else out.output_name = std::filesystem::path(ctx.file).stem().string();
    glm::vec3 eye, lookat, up;
    KILN_TRY(r.require({"EYE"}, f, p));
    KILN_TRY(json::read_vec3(ctx, *f, p, eye));
    KILN_TRY(r.require({"LOOKAT"}, f, p));
    std::string lookat_p = p;
    KILN_TRY(json::read_vec3(ctx, *f, p, lookat));
    KILN_TRY(r.require({"UP"}, f, p));
    KILN_TRY(json::read_vec3(ctx, *f, p, up));
    const glm::vec3 view = lookat - eye;
    const float dist = glm::length(view);
    if (!(dist > 0.0f)) return ctx.error(lookat_p, "LOOKAT equals EYE: the view direction is undefined");
    if (!(glm::length(up) > 0.0f)) return ctx.error(p, "UP is the zero vector");
    if (glm::length(glm::cross(view / dist, glm::normalize(up))) < 1e-6f)
        return ctx.error(p, "UP is parallel to the view direction (LOOKAT - EYE)");

    s.lens_radius = 0.0f;
    s.focal_distance = dist;
    KILN_TRY(r.find({"LENS_RADIUS", "LENSRADIUS", "APERTURE_RADIUS", "APERTURERADIUS"}, f, p));
    if (f) {
        KILN_TRY(json::read_float(ctx, *f, p, s.lens_radius));
        if (s.lens_radius < 0.0f) return ctx.error(p, "lens radius must be >= 0, got " + f->dump());
    }
    KILN_TRY(r.find({"FOCAL_DISTANCE", "FOCALDIST", "FOCALDISTANCE", "FOCAL_DIST", "FOCUS_DISTANCE", "FOCUSDISTANCE"},
                    f, p));
    if (f) {
        KILN_TRY(json::read_float(ctx, *f, p, s.focal_distance));
        if (!(s.focal_distance > 0.0f)) return ctx.error(p, "focal distance must be > 0, got " + f->dump());
    }
    r.warn_unknown();
    for (int i = 0; i < 3; ++i) {
        s.eye[i] = eye[i];
        s.lookat[i] = lookat[i];
        s.up[i] = up[i];
    }
    return Status::success();
}

Status Loader::transform(ObjectReader& r, glm::mat4& m) {
    glm::vec3 t(0.0f), rot(0.0f), sc(1.0f);
    const Json* f;
    std::string p;
    KILN_TRY(r.find({"TRANS", "TRANSLATION", "TRANSLATE", "POSITION", "POS"}, f, p));
    if (f) KILN_TRY(json::read_vec3(ctx, *f, p, t));
    KILN_TRY(r.find({"ROTAT", "ROT", "ROTATION", "ROTATE"}, f, p));
    if (f) KILN_TRY(json::read_vec3(ctx, *f, p, rot));
    KILN_TRY(r.find({"SCALE", "SIZE"}, f, p));
    if (f) {
        KILN_TRY(json::read_vec3(ctx, *f, p, sc));
        for (int i = 0; i < 3; ++i)
            if (sc[i] == 0.0f)
                return ctx.error(child_pointer(p, static_cast<size_t>(i)), "SCALE components must be non-zero");
    } else {
        // Students' spheres by centre and radius: the unit sphere has radius 0.5.
        KILN_TRY(r.find({"RADIUS"}, f, p));
        if (f) {
            float radius = 0.0f;
            KILN_TRY(json::read_float(ctx, *f, p, radius));
            if (!(radius > 0.0f)) return ctx.error(p, "RADIUS must be > 0, got " + f->dump());
            sc = glm::vec3(2.0f * radius);
        }
    }
    m = make_world_from_object(t, rot, sc);
    return Status::success();
}

/// Kiln's INSTANCES extension: the object once per entry, at the object's transform composed with
/// the entry's (world_from_object = object M * entry M: an entry places a copy in the object's
/// frame), with the entry's MATERIAL or else the object's. Without the key, the object itself.
Status Loader::placements(ObjectReader& r, const std::string& name, const glm::mat4& m, uint32_t material,
                          std::vector<ObjectPlacement>& result) {
    result.clear();
    const Json* f;
    std::string p;
    KILN_TRY(r.find({"INSTANCES"}, f, p));
    if (!f) {
        result.push_back({name, m, material});
        return Status::success();
    }
    if (!f->is_array() || f->empty())
        return ctx.error(p, "expected a non-empty array of {TRANS, ROTAT, SCALE, MATERIAL} objects, got " +
                                (f->is_array() ? std::string("an empty array") : json::type_name(*f)));
    for (size_t k = 0; k < f->size(); ++k) {
        const std::string ep = child_pointer(p, k);
        if (!(*f)[k].is_object()) return ctx.error(ep, "expected an object, got " + json::type_name((*f)[k]));
        ObjectReader entry(ctx, (*f)[k], ep);
        glm::mat4 local;
        KILN_TRY(transform(entry, local));
        const std::string entry_name = name + "/INSTANCES/" + std::to_string(k);
        uint32_t entry_material = format::kNone;
        KILN_TRY(object_material(entry, entry_name, false, entry_material));
        entry.warn_unknown();
        result.push_back({entry_name, m * local, entry_material != format::kNone ? entry_material : material});
    }
    return Status::success();
}


Status Loader::meshes(const Json& v, const std::string& ptr) {
    if (!v.is_object()) return ctx.error(ptr, "expected an object of named mesh files, got " + json::type_name(v));
    for (auto it = v.begin(); it != v.end(); ++it) {
        const std::string p = child_pointer(ptr, it.key());
        std::string written;
        if (it.value().is_object()) {
            ObjectReader r(ctx, it.value(), p);
            const Json* f;
            std::string fp;
            KILN_TRY(r.require({"FILE", "PATH", "FILENAME", "FILEPATH"}, f, fp));
            KILN_TRY(json::read_string(ctx, *f, fp, written));
            r.warn_unknown();
            mesh_table[it.key()] = {written, fp};
        } else {
            KILN_TRY(json::read_string(ctx, it.value(), p, written));
            mesh_table[it.key()] = {written, p};
        }
    }
    return Status::success();
}

/// Students' spellings of an object's mesh file (docs/scene-format.md, "Aliases").
constexpr std::initializer_list<const char*> kMeshPathKeys = {
    "FILE", "PATH", "FILENAME", "FILEPATH", "OBJFILE", "OBJ_FILE", "MESH_PATH", "MESHPATH", "MESH_FILE",
    "MESHFILE", "MODEL", "MODEL_PATH", "SRC"};

Status Loader::mesh_path(ObjectReader& r, const MeshRequest& req, std::string& path, std::string& path_p) {
    const Json* f;
    const Json* named;
    std::string p, named_p;
    const bool gltf_entry = req.kind[0] == 'G';
    if (gltf_entry) KILN_TRY(r.find({"Path", "PATH", "FILE", "FILENAME", "FILEPATH"}, f, p));
    else KILN_TRY(r.find(kMeshPathKeys, f, p));
    const std::string key = f ? r.last_key() : std::string();
    KILN_TRY(r.find({"MESH", "MESH_NAME", "MESHNAME"}, named, named_p));
    if (f && named) return ctx.error(r.pointer(), "give the mesh file (\"" + key + "\") or a \"MESH\", not both");
    std::string written;
    if (named) {
        KILN_TRY(json::read_string(ctx, *named, named_p, written));
        const auto it = mesh_table.find(written);
        if (it != mesh_table.end()) {
            path_p = named_p;
            KILN_TRY(resolve(it->second.first, it->second.second, "mesh file", {".obj", ".gltf", ".glb", ".ply"}, path));
            return Status::success();
        }
        ctx.warn(named_p, "\"" + written + "\" is not in the top-level \"Meshes\" table; read as the mesh file's path");
        p = named_p;
    } else if (f) {
        KILN_TRY(json::read_string(ctx, *f, p, written));
        if (!json::iequals(key, "FILE") && !json::iequals(key, "PATH"))
            ctx.warn(p, "\"" + key + "\" read as the mesh file (FILE)");
    } else {
        return ctx.error(r.pointer(), "missing required key \"FILE\" (the mesh file; or \"MESH\" naming an entry "
                                      "of the top-level \"Meshes\" table)");
    }
    path_p = p;
    return resolve(written, p, "mesh file", {".obj", ".gltf", ".glb", ".ply"}, path);
}

Status Loader::object_material(ObjectReader& r, const std::string& name, bool required, uint32_t& material) {
    const Json* f;
    std::string p;
    material = format::kNone;
    KILN_TRY(required ? r.require({"MATERIAL"}, f, p) : r.find({"MATERIAL"}, f, p));
    if (!f) return Status::success();
    std::string mat;
    // Some students' mesh objects list one material per file part; a single one is the override,
    // several leave the file's own materials (Kiln cannot tell which part each names).
    if (f->is_array() && !required && f->size() > 1) {
        ctx.warn(p, "a MATERIAL list of " + std::to_string(f->size()) + " (one per part) is not read; the mesh file's "
                                                                        "own materials are used");
        return Status::success();
    }
    if (f->is_array() && f->size() == 1 && (*f)[0].is_string()) {
        mat = (*f)[0].get<std::string>();
        ctx.warn(p, "a one-element MATERIAL list read as the material \"" + mat + "\"");
    } else {
        KILN_TRY(json::read_string(ctx, *f, p, mat));
    }
    const auto it = material_ids.find(mat);
    if (it != material_ids.end()) {
        material = it->second;
        return Status::success();
    }
    const std::string missing = "object '" + name + "' names material '" + mat + "', which /Materials does not define";
    // The course loader's MatNameToID[name] silently reads the first material for a typo.
    if (!options.lenient || out.materials.empty())
        return ctx.error(p, missing + (out.materials.empty() ? "" : " (--lenient uses the first material, as the "
                                                                    "course's loader does)"));
    ctx.warn(p, missing + "; --lenient: the first material '" + out.materials[0].name + "', as the course's loader does");
    material = 0;
    return Status::success();
}

Status Loader::mesh(ObjectReader& r, const MeshRequest& req) {
    std::string path, path_p;
    KILN_TRY(mesh_path(r, req, path, path_p));
    const MeshFormat fmt = mesh_format_from_path(path);
    if (fmt == MeshFormat::Unknown)
        return ctx.error(path_p, "'" + path + "' is not a .gltf, .glb, .obj or .ply file");
    if (req.required != MeshFormat::Unknown && fmt != req.required)
        return ctx.error(path_p, "the file's extension does not match the object's TYPE");
    uint32_t material;
    KILN_TRY(object_material(r, req.object_name, false, material));
    // The seed placed course-dialect GLTF entries without their node transforms; Kiln's mesh
    // objects follow glTF 2.0. "NodeTransforms" overrides either default.
    bool node_transforms = req.kind[0] != 'G';
    const Json* f;
    std::string p;
    KILN_TRY(r.find({"NodeTransforms", "NODE_TRANSFORMS"}, f, p));
    if (f) KILN_TRY(json::read_bool(ctx, *f, p, node_transforms));
    glm::mat4 m;
    KILN_TRY(transform(r, m));
    std::vector<ObjectPlacement> at;
    KILN_TRY(placements(r, req.object_name, m, material, at));
    r.warn_unknown();
    for (const ObjectPlacement& a : at) {
        const Status s = import_mesh(path, a.world_from_object, a.material, a.name, out,
                                     node_transforms ? GltfNodes::Hierarchy : GltfNodes::MeshesOnly);
        if (!s.ok()) return ctx.error(path_p, s.message());
    }
    return Status::success();
}

/// Object TYPEs that name a mesh file, and the format each requires.
struct MeshType {
    const char* name;
    MeshFormat format;
};
constexpr MeshType kMeshTypes[] = {
    {"mesh", MeshFormat::Unknown},  {"gltf", MeshFormat::Gltf},        {"glb", MeshFormat::Gltf},
    {"obj", MeshFormat::Obj},       {"ply", MeshFormat::Ply},          {"model", MeshFormat::Unknown},
    {"custom", MeshFormat::Unknown}, {"custom_obj", MeshFormat::Obj},  {"custom_gltf", MeshFormat::Gltf},
    {"trianglemesh", MeshFormat::Unknown}, {"triangle_mesh", MeshFormat::Unknown}};

Status Loader::analytic(ObjectReader& r, const std::string& op, const std::string& name, format::AnalyticType shape,
                        uint32_t material) {
    glm::mat4 m;
    KILN_TRY(transform(r, m));
    std::vector<ObjectPlacement> at;
    KILN_TRY(placements(r, name, m, material, at));
    r.warn_unknown();
    // INSTANCES of a sphere or cube are more analytic primitives (each is its own instance already).
    for (const ObjectPlacement& a : at) KILN_TRY(add_analytic(op, a, shape));
    return Status::success();
}

Status Loader::add_analytic(const std::string& op, const ObjectPlacement& at, format::AnalyticType shape) {
    const glm::mat4& m = at.world_from_object;
    const std::string& name = at.name;
    const uint32_t material = at.material;
    format::AnalyticPrimitive prim{};
    to_affine_3x4(m, prim.world_from_object);
    to_affine_3x4(glm::inverse(m), prim.object_from_world);
    if (shape == format::AnalyticType::Box) box_world_bounds(m, prim.bounds_min, prim.bounds_max);
    else sphere_world_bounds(m, prim.bounds_min, prim.bounds_max);
    // Finite inputs can still overflow (SCALE 1e30 squared, a near-singular inverse): the file
    // must never hold what the reader refuses.
    if (!all_finite(prim.world_from_object, 12) || !all_finite(prim.object_from_world, 12) ||
        !all_finite(prim.bounds_min, 3) || !all_finite(prim.bounds_max, 3))
        return ctx.error(op, "object '" + name + "': TRANS/ROTAT/SCALE give a transform, inverse or "
                                                 "bounds that overflow float (use smaller magnitudes)");
    prim.type = static_cast<uint32_t>(shape);
    prim.material = material;
    prim.object = static_cast<uint32_t>(out.objects.size());
    out.analytics.push_back(prim);

    ObjectIR obj;
    obj.kind = shape == format::AnalyticType::Box ? format::ObjectKind::Box : format::ObjectKind::Sphere;
    obj.name = name;
    obj.material = material;
    out.objects.push_back(obj);
    return Status::success();
}

/// rect / quad: the unit square [-0.5, 0.5]^2 in the object's xy plane, normal +z (the convention
/// of students' rect and quad intersectors and of CIS 561's SquarePlane). plane: the same square
/// in the xz plane, normal +y (students' plane intersectors). Two triangles; two-sided like every
/// opaque Kiln surface. docs/scene-format.md, "Objects".
Status Loader::unit_square(ObjectReader& r, const std::string& name, bool xz_plane, uint32_t material) {
    glm::mat4 m;
    KILN_TRY(transform(r, m));
    std::vector<ObjectPlacement> at;
    KILN_TRY(placements(r, name, m, material, at));
    r.warn_unknown();
    MeshData md;
    const float h = 0.5f;
    if (xz_plane) {
        md.positions = {{-h, 0.0f, h}, {h, 0.0f, h}, {h, 0.0f, -h}, {-h, 0.0f, -h}};
        md.normals.assign(4, glm::vec3(0.0f, 1.0f, 0.0f));
    } else {
        md.positions = {{-h, -h, 0.0f}, {h, -h, 0.0f}, {h, h, 0.0f}, {-h, h, 0.0f}};
        md.normals.assign(4, glm::vec3(0.0f, 0.0f, 1.0f));
    }
    // INSTANCES of a square are more squares: two triangles each, cheaper flattened than placed.
    for (const ObjectPlacement& a : at) KILN_TRY(add_square(md, a.world_from_object, a.name, r.pointer(), a.material));
    return Status::success();
}

/// Appends the quad `md` (4 corners) as two triangles and one mesh object.
Status Loader::add_square(const MeshData& square, const glm::mat4& m, const std::string& name, const std::string& ptr,
                          uint32_t material) {
    MeshData md = square;
    md.uvs = {{0.0f, 1.0f}, {1.0f, 1.0f}, {1.0f, 0.0f}, {0.0f, 0.0f}};
    md.indices = {0, 1, 2, 0, 2, 3};
    MeshScratch scratch;
    const AppendResult result = append_mesh(md, m, material, scratch, out);
    ObjectIR obj;
    obj.kind = format::ObjectKind::Mesh;
    obj.name = name;
    obj.material = material;
    obj.triangle_count = result.triangles;
    obj.dropped_triangles = result.dropped;
    out.objects.push_back(obj);
    if (result.triangles == 0) ctx.warn(ptr, "the square is degenerate under its transform (no triangles)");
    return Status::success();
}

bool is_square_type(const std::string& type) {
    return iequals(type, "rect") || iequals(type, "quad") || iequals(type, "rectangle") || iequals(type, "square") ||
           iequals(type, "squareplane") || iequals(type, "plane");
}

Status Loader::objects(const Json& v, const std::string& ptr) {
    if (!v.is_array()) return ctx.error(ptr, "expected an array of objects, got " + json::type_name(v));
    for (size_t i = 0; i < v.size(); ++i) {
        const std::string op = child_pointer(ptr, i);
        if (!v[i].is_object()) return ctx.error(op, "expected an object, got " + json::type_name(v[i]));
        ObjectReader r(ctx, v[i], op);
        const std::string name = "Objects/" + std::to_string(i);
        const Json* f;
        std::string p;
        KILN_TRY(r.require({"TYPE"}, f, p));
        std::string type;
        KILN_TRY(json::read_string(ctx, *f, p, type));
        const MeshType* mesh_type = nullptr;
        for (const MeshType& t : kMeshTypes)
            if (iequals(type, t.name)) mesh_type = &t;
        if (mesh_type) {
            KILN_TRY(mesh(r, {"Objects", name, mesh_type->format}));
            continue;
        }
        uint32_t material = format::kNone;
        const bool box = iequals(type, "cube") || iequals(type, "box");
        const bool square = is_square_type(type);
        if (box || square || iequals(type, "sphere")) {
            KILN_TRY(object_material(r, name, true, material));
            if (box) KILN_TRY(analytic(r, op, name, format::AnalyticType::Box, material));
            else if (square) KILN_TRY(unit_square(r, name, iequals(type, "plane"), material));
            else KILN_TRY(analytic(r, op, name, format::AnalyticType::Sphere, material));
            continue;
        }
        // An unknown TYPE with a mesh file is a mesh object under another name.
        bool has_file = false;
        for (const char* k : kMeshPathKeys) has_file = has_file || r.has_unused(k);
        if (has_file || r.has_unused("MESH")) {
            ctx.warn(p, "object TYPE \"" + type + "\" with a mesh file read as TYPE mesh");
            KILN_TRY(mesh(r, {"Objects", name, MeshFormat::Unknown}));
            continue;
        }
        const std::string expected = "(expected cube, sphere, rect, quad, plane, mesh, gltf, obj or ply)";
        if (!options.lenient)
            return ctx.error(p, "unknown object TYPE \"" + type + "\" " + expected +
                                    "; --lenient reads it as a sphere, as the course's loader does");
        ctx.warn(p, "unknown object TYPE \"" + type + "\" " + expected +
                        "; --lenient: read as a sphere, as the course's loader does");
        KILN_TRY(object_material(r, name, true, material));
        KILN_TRY(analytic(r, op, name, format::AnalyticType::Sphere, material));
    }
    return Status::success();
}

/// A top-level "Lights" list (some students keep area lights out of Objects): each entry becomes
/// an Emitting material "Lights/i" on its shape. A rect is either POSITION (a corner) with EDGE1
/// and EDGE2, or the unit square under TRANS/ROTAT/SCALE; cube and sphere take the transform.
Status Loader::light(const Json& v, const std::string& ptr, const std::string& name) {
    if (!v.is_object()) return ctx.error(ptr, "expected a light object, got " + json::type_name(v));
    ObjectReader r(ctx, v, ptr);
    const Json* f;
    std::string p;
    std::string shape;
    KILN_TRY(r.find({"GEOMTYPE", "GEOM_TYPE", "SHAPE"}, f, p));
    if (f) KILN_TRY(json::read_string(ctx, *f, p, shape));
    const Json* type_f;
    std::string type_p;
    KILN_TRY(r.find({"TYPE"}, type_f, type_p));
    if (shape.empty() && type_f) KILN_TRY(json::read_string(ctx, *type_f, type_p, shape));
    if (iequals(shape, "environment") || iequals(shape, "env") || iequals(shape, "sky")) {
        ctx.warn(ptr, "an environment light without a map is not read (give an EnvironmentMap)");
        return Status::success();
    }
    glm::vec3 color(1.0f);
    float strength = 1.0f;
    KILN_TRY(r.find({"EMISSION", "RADIANCE", "L"}, f, p));
    const bool radiance = f != nullptr;
    if (f) KILN_TRY(json::read_vec3(ctx, *f, p, color));
    else {
        KILN_TRY(r.find({"RGB", "COLOR", "COLOUR"}, f, p));
        if (f) KILN_TRY(json::read_vec3(ctx, *f, p, color));
    }
    KILN_TRY(r.find({"EMITTANCE", "INTENSITY", "STRENGTH", "POWER"}, f, p));
    if (f) KILN_TRY(json::read_float(ctx, *f, p, strength));
    if (color.x < 0.0f || color.y < 0.0f || color.z < 0.0f || strength < 0.0f)
        return ctx.error(ptr, "a light's colour and strength must be >= 0");
    MaterialIR ir;
    ir.name = name;
    ir.material = make_material(format::MaterialType::Emitting, radiance ? glm::min(color, glm::vec3(1.0f)) : color);
    for (int i = 0; i < 3; ++i) ir.material.emission[i] = color[i] * strength;
    if (!all_finite(ir.material.emission, 3))
        return ctx.error(ptr, "the light's radiance (colour x strength) does not fit a 32-bit float");
    const uint32_t material = static_cast<uint32_t>(out.materials.size());
    out.materials.push_back(ir);

    const Json* edge1;
    const Json* edge2;
    std::string e1p, e2p;
    KILN_TRY(r.find({"EDGE1", "U"}, edge1, e1p));
    KILN_TRY(r.find({"EDGE2", "V"}, edge2, e2p));
    if (edge1 && edge2) {
        glm::vec3 corner(0.0f), u, w;
        KILN_TRY(r.require({"POSITION", "CORNER", "ORIGIN"}, f, p));
        KILN_TRY(json::read_vec3(ctx, *f, p, corner));
        KILN_TRY(json::read_vec3(ctx, *edge1, e1p, u));
        KILN_TRY(json::read_vec3(ctx, *edge2, e2p, w));
        r.warn_unknown();
        MeshData md;
        md.positions = {corner, corner + u, corner + u + w, corner + w};
        return add_square(md, glm::mat4(1.0f), name, ptr, material);
    }
    if (is_square_type(shape) || iequals(shape, "area") || iequals(shape, "arealight") || shape.empty())
        return unit_square(r, name, iequals(shape, "plane"), material);
    const std::string op = ptr;
    if (iequals(shape, "sphere")) return analytic(r, op, name, format::AnalyticType::Sphere, material);
    if (iequals(shape, "cube") || iequals(shape, "box")) return analytic(r, op, name, format::AnalyticType::Box, material);
    return ctx.error(type_f ? type_p : ptr, "unknown light shape \"" + shape + "\" (expected rect, quad, plane, sphere or cube)");
}

Status Loader::lights(const Json& v, const std::string& ptr) {
    if (v.is_array()) {
        for (size_t i = 0; i < v.size(); ++i) KILN_TRY(light(v[i], child_pointer(ptr, i), "Lights/" + std::to_string(i)));
        return Status::success();
    }
    if (v.is_object()) {
        for (auto it = v.begin(); it != v.end(); ++it)
            KILN_TRY(light(it.value(), child_pointer(ptr, it.key()), "Lights/" + it.key()));
        return Status::success();
    }
    return ctx.error(ptr, "expected an array of lights, got " + json::type_name(v));
}

Status Loader::gltf_list(const Json& v, const std::string& ptr) {
    if (v.is_object()) { // one entry written without its array
        ctx.warn(ptr, "a single glTF entry (an object, not an array of entries) read as a list of one");
        ObjectReader r(ctx, v, ptr);
        return mesh(r, {"GLTF", "GLTF/0", MeshFormat::Unknown});
    }
    if (!v.is_array()) return ctx.error(ptr, "expected an array of glTF entries, got " + json::type_name(v));
    for (size_t i = 0; i < v.size(); ++i) {
        const std::string op = child_pointer(ptr, i);
        if (!v[i].is_object()) return ctx.error(op, "expected an object, got " + json::type_name(v[i]));
        ObjectReader r(ctx, v[i], op);
        KILN_TRY(mesh(r, {"GLTF", "GLTF/" + std::to_string(i), MeshFormat::Unknown}));
    }
    return Status::success();
}

Status Loader::environment(const Json& v, const std::string& ptr) {
    std::string rel;
    std::string path_p = ptr;
    EnvironmentIR env;
    if (v.is_string()) {
        rel = v.get<std::string>();
    } else {
        if (!v.is_object()) return ctx.error(ptr, "expected an object or a file name, got " + json::type_name(v));
        ObjectReader r(ctx, v, ptr);
        const Json* f;
        std::string p;
        KILN_TRY(r.require({"FILE", "PATH", "ENVFILE", "FILENAME", "FILEPATH", "HDR", "HDRI", "MAP"}, f, p));
        KILN_TRY(json::read_string(ctx, *f, p, rel));
        path_p = p;
        KILN_TRY(r.find({"INTENSITY", "STRENGTH", "EMITTANCE", "SCALE"}, f, p));
        if (f) {
            float intensity;
            KILN_TRY(json::read_float(ctx, *f, p, intensity));
            if (intensity < 0.0f) return ctx.error(p, "INTENSITY must be >= 0, got " + f->dump());
            env.intensity = intensity;
        }
        KILN_TRY(r.find({"ROTATION", "ROT", "ROTAT"}, f, p));
        if (f) {
            glm::vec3 rot;
            float angle;
            if (f->is_array()) {
                KILN_TRY(json::read_vec3(ctx, *f, p, rot));
            } else {
                KILN_TRY(json::read_float(ctx, *f, p, angle));
                rot = glm::vec3(0.0f, angle, 0.0f); // one number: about +y (up)
            }
            environment_rotation(rot.x, rot.y, rot.z, env.world_from_env);
        }
        // Students tag equirectangular maps ("TYPE": "LatLong", "skybox"); Kiln reads only those.
        KILN_TRY(r.find({"TYPE"}, f, p));
        r.warn_unknown();
    }
    std::string path;
    KILN_TRY(resolve(rel, path_p, "environment map", {".hdr", ".exr"}, path));
    if (const Status s = cached_environment_image(out.cache, path, env, &out.warnings); !s.ok())
        return ctx.error(path_p, s.message());
    env.scene_default = true;
    out.environments.insert(out.environments.begin(), std::move(env));
    return Status::success();
}

/// Top-level keys the loader reads, for the "no primitives" message.
constexpr const char* kTopLevelKeys[] = {"Materials", "Camera", "Objects", "GLTF", "Meshes", "Lights", "EnvironmentMap",
                                         "EnvMap", "Environment", "Environment_Map", "EnvironmentHDR",
                                         "Background", "Skybox"};

std::string unread_top_level_keys(const Json& root) {
    std::string s;
    for (auto it = root.begin(); it != root.end(); ++it) {
        bool known = false;
        for (const char* k : kTopLevelKeys) known = known || iequals(it.key(), k);
        if (!known) s += (s.empty() ? "\"" : ", \"") + it.key() + "\"";
    }
    return s;
}

} // namespace

Status load_scene_json_text(const std::string& text, const std::string& path, SceneIR& out,
                            const SceneLoadOptions& options) {
    Json root;
    KILN_TRY(parse_json(text, path, root));
    Loader loader{{path, &out.warnings}, out, options,
                  {std::filesystem::path(path).parent_path().string(), options.search_paths}, {}, {}};
    const Context& ctx = loader.ctx;
    if (!root.is_object()) return ctx.error("", "expected a JSON object at the top level, got " + json::type_name(root));
    out.source_file = path;

    ObjectReader r(ctx, root, "");
    const Json* f;
    std::string p;
    KILN_TRY(r.find({"Materials"}, f, p));
    if (f) KILN_TRY(loader.materials(*f, p));
    KILN_TRY(r.require({"Camera"}, f, p));
    KILN_TRY(loader.camera(*f, p));
    KILN_TRY(r.find({"Meshes"}, f, p));
    if (f) KILN_TRY(loader.meshes(*f, p));
    KILN_TRY(r.find({"Objects"}, f, p));
    if (f) KILN_TRY(loader.objects(*f, p));
    KILN_TRY(r.find({"GLTF"}, f, p));
    if (f) KILN_TRY(loader.gltf_list(*f, p));
    KILN_TRY(r.find({"Lights"}, f, p));
    if (f) KILN_TRY(loader.lights(*f, p));
    KILN_TRY(r.find({"EnvironmentMap", "EnvMap", "Environment", "Environment_Map", "EnvironmentHDR", "Background",
                     "Skybox"},
                    f, p));
    if (f) KILN_TRY(loader.environment(*f, p));
    r.warn_unknown();

    if (out.analytics.empty() && !has_world_triangles(out)) {
        const std::string unread = unread_top_level_keys(root);
        return Status::error(path + ": the scene has no primitives (no Objects and no mesh triangles)" +
                             (unread.empty() ? std::string()
                                             : "; top-level keys Kiln does not read: " + unread +
                                                   " (docs/scene-format.md lists the schema)"));
    }
    return Status::success();
}

Status load_scene_json(const std::string& path, SceneIR& out, const SceneLoadOptions& options) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status::error(path + ": cannot open scene file");
    std::ostringstream ss;
    ss << in.rdbuf();
    return load_scene_json_text(ss.str(), path, out, options);
}

} // namespace kiln::compiler
