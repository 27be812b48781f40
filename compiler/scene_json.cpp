/// \file
/// Course-dialect JSON scenes: Materials, Camera, Objects, GLTF, EnvironmentMap.

#include "compiler/scene_json.h"

#include "compiler/environment_import.h"
#include "compiler/json_reader.h"
#include "compiler/mesh_builder.h"
#include "compiler/mesh_import.h"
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

std::string resolve_path(const std::string& base_dir, std::string p) {
    std::replace(p.begin(), p.end(), '\\', '/');
    std::filesystem::path fp(p);
    if (fp.is_relative()) fp = std::filesystem::path(base_dir) / fp;
    return fp.lexically_normal().string();
}

struct Loader {
    Context ctx;
    SceneIR& out;
    std::string base_dir;
    std::map<std::string, uint32_t> material_ids;

    Status materials(const Json& v, const std::string& ptr);
    Status material(const Json& v, const std::string& name, const std::string& ptr);
    Status camera(const Json& v, const std::string& ptr);
    Status transform(ObjectReader& r, glm::mat4& m);
    Status objects(const Json& v, const std::string& ptr);
    Status gltf_list(const Json& v, const std::string& ptr);
    Status mesh(ObjectReader& r, const char* kind, const std::string& object_name, MeshFormat required);
    Status environment(const Json& v, const std::string& ptr);
};

Status Loader::materials(const Json& v, const std::string& ptr) {
    if (!v.is_object()) return ctx.error(ptr, "expected an object of named materials, got " + json::type_name(v));
    for (auto it = v.begin(); it != v.end(); ++it) KILN_TRY(material(it.value(), it.key(), child_pointer(ptr, it.key())));
    return Status::success();
}

Status Loader::material(const Json& v, const std::string& name, const std::string& ptr) {
    using format::MaterialType;
    if (!v.is_object()) return ctx.error(ptr, "expected a material object, got " + json::type_name(v));
    ObjectReader r(ctx, v, ptr);
    const Json* f;
    std::string p;
    KILN_TRY(r.require({"TYPE"}, f, p));
    std::string type_s;
    KILN_TRY(json::read_string(ctx, *f, p, type_s));
    MaterialType type;
    if (iequals(type_s, "Diffuse")) type = MaterialType::Diffuse;
    else if (iequals(type_s, "Emitting")) type = MaterialType::Emitting;
    else if (iequals(type_s, "Specular")) type = MaterialType::Specular;
    else if (iequals(type_s, "Transmissive")) type = MaterialType::Transmissive;
    else if (iequals(type_s, "Dielectric")) type = MaterialType::Dielectric;
    else if (iequals(type_s, "Pbr")) type = MaterialType::Pbr;
    else
        return ctx.error(p, "unknown material TYPE \"" + type_s +
                                "\" (expected Diffuse, Emitting, Specular, Transmissive, Dielectric or Pbr)");

    glm::vec3 rgb;
    KILN_TRY(r.require({"RGB"}, f, p));
    KILN_TRY(json::read_vec3(ctx, *f, p, rgb));
    if (rgb.x < 0.0f || rgb.y < 0.0f || rgb.z < 0.0f) return ctx.error(p, "RGB components must be >= 0");
    if (type != MaterialType::Emitting && (rgb.x > 1.0f || rgb.y > 1.0f || rgb.z > 1.0f))
        ctx.warn(p, "RGB above 1 on a non-emitting material reflects more light than it receives");
    format::Material m = make_material(type, rgb);
    if (type == MaterialType::Pbr) m.roughness = 0.5f; // Kiln's documented default for Pbr

    auto unit_range = [&](std::initializer_list<const char*> names, const char* what, float& dst) -> Status {
        KILN_TRY(r.find(names, f, p));
        if (!f) return Status::success();
        KILN_TRY(json::read_float(ctx, *f, p, dst));
        if (dst < 0.0f || dst > 1.0f) return ctx.error(p, std::string(what) + " must be in [0, 1], got " + f->dump());
        return Status::success();
    };
    float emittance = 0.0f;
    KILN_TRY(type == MaterialType::Emitting ? r.require({"EMITTANCE"}, f, p) : r.find({"EMITTANCE"}, f, p));
    if (f) {
        KILN_TRY(json::read_float(ctx, *f, p, emittance));
        if (emittance < 0.0f) return ctx.error(p, "EMITTANCE must be >= 0, got " + f->dump());
        if (type == MaterialType::Emitting && emittance == 0.0f) ctx.warn(p, "Emitting material with EMITTANCE 0");
    }
    if (type == MaterialType::Emitting || emittance > 0.0f)
        for (int i = 0; i < 3; ++i) m.emission[i] = rgb[i] * emittance;
    KILN_TRY(r.find({"IOR"}, f, p));
    if (f) {
        KILN_TRY(json::read_float(ctx, *f, p, m.ior));
        if (!(m.ior > 0.0f)) return ctx.error(p, "IOR must be > 0, got " + f->dump());
    }
    KILN_TRY(unit_range({"ROUGHNESS"}, "ROUGHNESS", m.roughness));
    KILN_TRY(unit_range({"METALLIC"}, "METALLIC", m.metallic));
    KILN_TRY(unit_range({"TRANSMISSIVE"}, "TRANSMISSIVE", m.transmission));
    KILN_TRY(r.find({"REFLECTIONODDS"}, f, p));
    if (f) {
        KILN_TRY(json::read_float(ctx, *f, p, m.reflection_odds));
        if (m.reflection_odds < 0.0f || m.reflection_odds > 1.0f)
            return ctx.error(p, "REFLECTIONODDS must be in [0, 1], got " + f->dump());
    }
    r.warn_unknown();

    material_ids[name] = static_cast<uint32_t>(out.materials.size());
    MaterialIR ir;
    ir.name = name;
    ir.material = m;
    out.materials.push_back(ir);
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
    KILN_TRY(r.find({"TRANS", "TRANSLATION"}, f, p));
    if (f) KILN_TRY(json::read_vec3(ctx, *f, p, t));
    KILN_TRY(r.find({"ROTAT", "ROT", "ROTATION"}, f, p));
    if (f) KILN_TRY(json::read_vec3(ctx, *f, p, rot));
    KILN_TRY(r.find({"SCALE"}, f, p));
    if (f) {
        KILN_TRY(json::read_vec3(ctx, *f, p, sc));
        for (int i = 0; i < 3; ++i)
            if (sc[i] == 0.0f)
                return ctx.error(child_pointer(p, static_cast<size_t>(i)), "SCALE components must be non-zero");
    }
    m = make_world_from_object(t, rot, sc);
    return Status::success();
}

Status Loader::mesh(ObjectReader& r, const char* kind, const std::string& object_name, MeshFormat required) {
    const Json* f;
    std::string p;
    KILN_TRY(r.require({kind[0] == 'G' ? "Path" : "FILE", "PATH", "FILE"}, f, p));
    std::string rel;
    KILN_TRY(json::read_string(ctx, *f, p, rel));
    const std::string path = resolve_path(base_dir, rel);
    const std::string path_p = p;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        return ctx.error(path_p, "mesh file '" + path + "' not found");
    const MeshFormat fmt = mesh_format_from_path(path);
    if (fmt == MeshFormat::Unknown)
        return ctx.error(path_p, "'" + path + "' is not a .gltf, .glb, .obj or .ply file");
    if (required != MeshFormat::Unknown && fmt != required)
        return ctx.error(path_p, "the file's extension does not match the object's TYPE");

    uint32_t material = format::kNone;
    KILN_TRY(r.find({"MATERIAL"}, f, p));
    if (f) {
        std::string name;
        KILN_TRY(json::read_string(ctx, *f, p, name));
        const auto it = material_ids.find(name);
        if (it == material_ids.end())
            return ctx.error(p, "object '" + object_name + "' names material '" + name +
                                    "', which /Materials does not define");
        material = it->second;
    }
    // The seed placed course-dialect GLTF entries without their node transforms; Kiln's mesh
    // objects follow glTF 2.0. "NodeTransforms" overrides either default.
    bool node_transforms = kind[0] != 'G';
    KILN_TRY(r.find({"NodeTransforms", "NODE_TRANSFORMS"}, f, p));
    if (f) KILN_TRY(json::read_bool(ctx, *f, p, node_transforms));
    glm::mat4 m;
    KILN_TRY(transform(r, m));
    r.warn_unknown();
    const Status s = import_mesh(path, m, material, object_name, out,
                                 node_transforms ? GltfNodes::Hierarchy : GltfNodes::MeshesOnly);
    if (!s.ok()) return ctx.error(path_p, s.message());
    return Status::success();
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
        if (iequals(type, "mesh")) { KILN_TRY(mesh(r, "FILE", name, MeshFormat::Unknown)); continue; }
        if (iequals(type, "gltf")) { KILN_TRY(mesh(r, "FILE", name, MeshFormat::Gltf)); continue; }
        if (iequals(type, "obj")) { KILN_TRY(mesh(r, "FILE", name, MeshFormat::Obj)); continue; }
        if (iequals(type, "ply")) { KILN_TRY(mesh(r, "FILE", name, MeshFormat::Ply)); continue; }
        format::AnalyticType shape;
        if (iequals(type, "cube")) shape = format::AnalyticType::Box;
        else if (iequals(type, "sphere")) shape = format::AnalyticType::Sphere;
        else return ctx.error(p, "unknown object TYPE \"" + type + "\" (expected cube, sphere, mesh, gltf, obj or ply)");

        KILN_TRY(r.require({"MATERIAL"}, f, p));
        std::string mat;
        KILN_TRY(json::read_string(ctx, *f, p, mat));
        const auto it = material_ids.find(mat);
        if (it == material_ids.end())
            return ctx.error(p, "object '" + name + "' names material '" + mat + "', which /Materials does not define");
        glm::mat4 m;
        KILN_TRY(transform(r, m));
        r.warn_unknown();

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
        prim.material = it->second;
        prim.object = static_cast<uint32_t>(out.objects.size());
        out.analytics.push_back(prim);

        ObjectIR obj;
        obj.kind = shape == format::AnalyticType::Box ? format::ObjectKind::Box : format::ObjectKind::Sphere;
        obj.name = name;
        obj.material = it->second;
        out.objects.push_back(obj);
    }
    return Status::success();
}

Status Loader::gltf_list(const Json& v, const std::string& ptr) {
    if (!v.is_array()) return ctx.error(ptr, "expected an array of glTF entries, got " + json::type_name(v));
    for (size_t i = 0; i < v.size(); ++i) {
        const std::string op = child_pointer(ptr, i);
        if (!v[i].is_object()) return ctx.error(op, "expected an object, got " + json::type_name(v[i]));
        ObjectReader r(ctx, v[i], op);
        KILN_TRY(mesh(r, "GLTF", "GLTF/" + std::to_string(i), MeshFormat::Unknown));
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
        KILN_TRY(r.require({"FILE", "PATH"}, f, p));
        KILN_TRY(json::read_string(ctx, *f, p, rel));
        path_p = p;
        KILN_TRY(r.find({"INTENSITY"}, f, p));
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
        r.warn_unknown();
    }
    const std::string path = resolve_path(base_dir, rel);
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
        return ctx.error(path_p, "environment map '" + path + "' not found");
    if (const Status s = load_environment_image(path, env, &out.warnings); !s.ok())
        return ctx.error(path_p, s.message());
    env.scene_default = true;
    out.environments.insert(out.environments.begin(), std::move(env));
    return Status::success();
}

} // namespace

Status load_scene_json_text(const std::string& text, const std::string& path, SceneIR& out) {
    Json root;
    KILN_TRY(parse_json(text, path, root));
    Loader loader{{path, &out.warnings}, out, std::filesystem::path(path).parent_path().string(), {}};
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
    KILN_TRY(r.find({"Objects"}, f, p));
    if (f) KILN_TRY(loader.objects(*f, p));
    KILN_TRY(r.find({"GLTF"}, f, p));
    if (f) KILN_TRY(loader.gltf_list(*f, p));
    KILN_TRY(r.find({"EnvironmentMap", "EnvMap", "Environment", "Environment_Map"}, f, p));
    if (f) KILN_TRY(loader.environment(*f, p));
    r.warn_unknown();

    if (out.analytics.empty() && out.triangle_positions.empty())
        return Status::error(path + ": the scene has no primitives (no Objects and no mesh triangles)");
    return Status::success();
}

Status load_scene_json(const std::string& path, SceneIR& out) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status::error(path + ": cannot open scene file");
    std::ostringstream ss;
    ss << in.rdbuf();
    return load_scene_json_text(ss.str(), path, out);
}

} // namespace kiln::compiler
