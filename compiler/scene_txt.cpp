/// \file
/// Legacy `.txt` scenes: the block structure, the camera and the objects, translated to the
/// course JSON; materials are in scene_txt_material.cpp, loading and --to-json in
/// scene_txt_convert.cpp.

#include "compiler/scene_txt.h"

#include "compiler/scene_txt_material.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

namespace kiln::compiler {

namespace {

using Json = nlohmann::ordered_json;
using txt::Block;
using txt::Line;
using txt::Source;
using txt::SourceMap;

/// A frame number or an id: a whole number in [0, 2^31) (checked before any integer conversion).
bool is_index(double v) { return v >= 0.0 && v < 2147483648.0 && v == std::floor(v); }

/// Index one past the block opened at lines[open]: the first blank line or block opener.
size_t block_end(const std::vector<Line>& lines, size_t open) {
    size_t i = open + 1;
    while (i < lines.size() && !lines[i].blank() && !txt::opens_block(lines[i])) ++i;
    return i;
}

/// Like block_end, but the object's own lines never open a block: its first two (the type, then
/// `material n`) and any `material n` in lower case, as the course wrote it (students moved it).
size_t object_block_end(const std::vector<Line>& lines, size_t open) {
    size_t i = open + 1;
    for (size_t own = 0; i < lines.size() && !lines[i].blank(); ++i) {
        if (lines[i].comment) continue;
        if (own++ >= 2 && txt::opens_block(lines[i]) && lines[i].tokens[0] != "material") break;
    }
    return i;
}

/// v0 (2012-2015 starter) materials have 10 lines; the generations after, 7.
size_t course_material_lines(const std::vector<Line>& lines) {
    for (const Line& l : lines) {
        const std::string k = l.key();
        if (k == "SCATTER" || k == "ABSCOEFF" || k == "RSCTCOEFF" || k == "FRAME") return 10;
    }
    return 7;
}

/// The body lines of a block that apply to frame `frame`: those outside any `frame k` section
/// and those of section `frame`. Comment lines are dropped.
Status select_frame(const Source& src, const std::vector<Line>& lines, size_t first, size_t end,
                    const Line& open, uint32_t frame, std::vector<const Line*>& out) {
    std::vector<uint64_t> frames;
    bool in_other_frame = false;
    for (size_t i = first; i < end; ++i) {
        const Line& l = lines[i];
        if (l.comment) continue;
        if (l.key() == "FRAME") {
            uint64_t k = 0;
            double v;
            KILN_TRY(src.number(l, v));
            if (!is_index(v))
                return src.error(l, l.tokens[0], "expected a frame number (0, 1, ...), got " + l.tokens[1]);
            k = static_cast<uint64_t>(v);
            frames.push_back(k);
            in_other_frame = k != frame;
            continue;
        }
        if (!in_other_frame) out.push_back(&l);
    }
    if (!frames.empty() && std::find(frames.begin(), frames.end(), uint64_t{frame}) == frames.end()) {
        std::string list;
        for (uint64_t k : frames) list += (list.empty() ? "" : ", ") + std::to_string(k);
        return src.error(open, open.tokens[0], "has no frame " + std::to_string(frame) + " (--frame; its frames: " +
                                                   list + ")");
    }
    return Status::success();
}

Json vec3_json(const glm::dvec3& v) { return Json::array({v.x, v.y, v.z}); }

/// One key line's value, remembered with its line.
struct KeyLine {
    const Line* line = nullptr;
    glm::dvec3 v{0.0};
};

class Translator {
  public:
    Translator(const Source& src, const std::vector<Line>& lines, const TxtSceneOptions& options, TxtTranslation& out)
        : src_(src), lines_(lines), options_(options), out_(out) {}

    Status run();

  private:
    Status material(size_t open, size_t end);
    Status camera(size_t open, size_t end);
    Status object(size_t open, size_t end);
    Status object_type(const Line& line, Json& obj, const std::string& ptr, bool& mesh);
    Status object_material(const Line& line, bool mesh, const std::string& ptr, Json& obj);
    Status check_materials();
    void note(const std::string& pointer, const Line& line) {
        out_.sources.emplace_back(pointer, src_.where(line, line.tokens[0]));
    }

    const Source& src_;
    const std::vector<Line>& lines_;
    const TxtSceneOptions& options_;
    TxtTranslation& out_;
    Json materials_ = Json::object();
    Json camera_;
    const Line* camera_line_ = nullptr;
    Json objects_ = Json::array();
    /// Objects' `material n` lines, checked once every material is read.
    std::vector<std::pair<std::string, const Line*>> material_refs_;
};

Status Translator::run() {
    for (size_t i = 0; i < lines_.size();) {
        const Line& l = lines_[i];
        if (l.blank() || l.comment) {
            ++i;
            continue;
        }
        const std::string k = l.key();
        if (k != "MATERIAL" && k != "CAMERA" && k != "OBJECT") {
            // The course's loader skipped every other top-level line; say so, as it may be a typo.
            src_.warn(l, l.tokens[0], "outside any MATERIAL, CAMERA or OBJECT block; ignored");
            ++i;
            continue;
        }
        const size_t end = k == "OBJECT" ? object_block_end(lines_, i) : block_end(lines_, i);
        if (k == "MATERIAL") KILN_TRY(material(i, end));
        else if (k == "CAMERA") KILN_TRY(camera(i, end));
        else KILN_TRY(object(i, end));
        i = end;
    }
    if (!camera_line_) return Status::error(src_.file() + ": no CAMERA block (every legacy scene has one)");
    KILN_TRY(check_materials());
    out_.document = Json::object();
    out_.document["Materials"] = std::move(materials_);
    out_.document["Camera"] = std::move(camera_);
    out_.document["Objects"] = std::move(objects_);
    return Status::success();
}

Status Translator::material(size_t open, size_t end) {
    const Line& l = lines_[open];
    if (l.tokens.size() < 2) return src_.error(l, l.tokens[0], "expected MATERIAL <id>");
    const std::string id = l.tokens[1];
    double v;
    if (!txt::parse_number(id, v) || !is_index(v))
        return src_.error(l, l.tokens[0], "expected a material id (0, 1, ...), got " + id);
    const std::string name = std::to_string(static_cast<int64_t>(v));
    if (materials_.contains(name)) return src_.error(l, l.tokens[0], "material " + name + " is defined twice");
    if (v != static_cast<double>(materials_.size()))
        src_.warn(l, l.tokens[0], "ids are not sequential (the course expected " + std::to_string(materials_.size()) +
                                      "); objects refer to it as material " + name);
    const std::string ptr = "/Materials/" + name;
    note(ptr, l);
    Json m;
    KILN_TRY(txt::read_material(src_, Block{lines_, open, end}, course_material_lines(lines_), ptr, m, out_.sources));
    materials_[name] = std::move(m);
    return Status::success();
}

/// Camera key spellings: the course's, the 2015 starter's DOF keys and the JSON dialect's DoF keys.
std::string camera_key(const std::string& key) {
    static const std::map<std::string, std::string> kAliases = {
        {"DOF_DIST", "DOF_DIST"},       {"FOCAL_DISTANCE", "DOF_DIST"}, {"FOCALDIST", "DOF_DIST"},
        {"FOCAL_DIST", "DOF_DIST"},     {"FOCUS_DISTANCE", "DOF_DIST"}, {"FOCALDISTANCE", "DOF_DIST"},
        {"FOCUSDIST", "DOF_DIST"},      {"DOF_APER", "DOF_APER"},       {"LENS_RADIUS", "DOF_APER"},
        {"LENSRADIUS", "DOF_APER"},     {"APERTURE", "DOF_APER"},       {"APERTURE_RADIUS", "DOF_APER"},
        {"APERTURERADIUS", "DOF_APER"}, {"DOF_APERTURE", "DOF_APER"},   {"LENS", "DOF_APER"},
    };
    const auto it = kAliases.find(key);
    if (it != kAliases.end()) return it->second;
    for (const char* k : {"RES", "FOVY", "ITERATIONS", "DEPTH", "FILE", "EYE", "VIEW", "LOOKAT", "UP", "SPP"})
        if (key == k) return key;
    return "";
}

Status Translator::camera(size_t open, size_t end) {
    const Line& l = lines_[open];
    if (camera_line_)
        return src_.error(l, l.tokens[0], "a second CAMERA block (the first is at line " +
                                              std::to_string(camera_line_->number) + ")");
    camera_line_ = &l;
    std::vector<const Line*> body;
    KILN_TRY(select_frame(src_, lines_, open + 1, end, l, options_.frame, body));
    std::map<std::string, KeyLine> keys;
    std::string file;
    for (const Line* line : body) {
        const std::string k = camera_key(line->key());
        if (k.empty()) {
            KILN_TRY(src_.unknown(*line, line->tokens[0], "unknown camera key"));
            continue;
        }
        if (keys.count(k)) src_.warn(*line, line->tokens[0], "given twice in the camera; this line wins");
        KeyLine& kl = keys[k];
        kl.line = line;
        if (k == "FILE") KILN_TRY(src_.rest(*line, file));
        else if (k == "RES") KILN_TRY(src_.numbers(*line, 2, &kl.v.x));
        else if (k == "EYE" || k == "VIEW" || k == "LOOKAT" || k == "UP") KILN_TRY(src_.vec3(*line, kl.v));
        else KILN_TRY(src_.number(*line, kl.v.x));
    }
    for (const char* k : {"RES", "FOVY", "EYE", "UP"})
        if (!keys.count(k)) return src_.error(l, l.tokens[0], std::string("the camera has no ") + k + " line");
    if (!keys.count("VIEW") && !keys.count("LOOKAT"))
        return src_.error(l, l.tokens[0], "the camera has no LOOKAT (or VIEW) line");
    if (!keys.count("ITERATIONS") && !keys.count("SPP"))
        return src_.error(l, l.tokens[0], "the camera has no ITERATIONS line");
    if (keys.count("VIEW") && keys.count("LOOKAT")) {
        src_.warn(*keys["VIEW"].line, "VIEW", "both VIEW and LOOKAT given; LOOKAT wins");
        keys.erase("VIEW");
    }

    Json cam = Json::object();
    const auto put = [&](const char* json_key, const char* key, Json value) {
        cam[json_key] = std::move(value);
        note(std::string("/Camera/") + json_key, *keys[key].line);
    };
    const auto positive_int = [&](const char* key, size_t index, uint64_t& v) {
        return src_.positive_int(*keys[key].line, index, std::string(key) == "RES" ? 65536.0 : 2147483647.0, v);
    };
    uint64_t w, h;
    KILN_TRY(positive_int("RES", 1, w));
    KILN_TRY(positive_int("RES", 2, h));
    put("RES", "RES", Json::array({w, h}));
    const double fovy = keys["FOVY"].v.x;
    if (!(fovy > 0.0 && fovy < 90.0))
        return src_.error(*keys["FOVY"].line, "FOVY", "degrees, half-angle, must be in (0, 90), got " +
                                                          keys["FOVY"].line->tokens[1]);
    put("FOVY", "FOVY", fovy);
    uint64_t iterations = 1, spp = 1, depth = 8;
    if (keys.count("ITERATIONS")) KILN_TRY(positive_int("ITERATIONS", 1, iterations));
    if (keys.count("SPP")) KILN_TRY(positive_int("SPP", 1, spp));
    if (iterations * spp > 2147483647u)
        return src_.error(*keys["SPP"].line, "SPP", "ITERATIONS x SPP exceeds 2147483647 samples per pixel");
    put("ITERATIONS", keys.count("ITERATIONS") ? "ITERATIONS" : "SPP", iterations * spp);
    if (keys.count("DEPTH")) {
        KILN_TRY(positive_int("DEPTH", 1, depth));
        put("DEPTH", "DEPTH", depth);
    } else {
        src_.warn(l, l.tokens[0], "no DEPTH line (the 2012-2014 format has none): Kiln uses 8, as every later base scene");
        cam["DEPTH"] = depth;
    }
    if (!file.empty()) put("FILE", "FILE", std::filesystem::path(file).stem().string());
    const glm::dvec3 eye = keys["EYE"].v;
    put("EYE", "EYE", vec3_json(eye));
    if (keys.count("VIEW")) {
        if (keys["VIEW"].v == glm::dvec3(0.0)) return src_.error(*keys["VIEW"].line, "VIEW", "the view direction is zero");
        put("LOOKAT", "VIEW", vec3_json(eye + keys["VIEW"].v));
    } else {
        put("LOOKAT", "LOOKAT", vec3_json(keys["LOOKAT"].v));
    }
    put("UP", "UP", vec3_json(keys["UP"].v));
    if (keys.count("DOF_APER")) {
        if (keys["DOF_APER"].v.x < 0.0)
            return src_.error(*keys["DOF_APER"].line, keys["DOF_APER"].line->tokens[0], "must be >= 0");
        put("LENS_RADIUS", "DOF_APER", keys["DOF_APER"].v.x);
    }
    if (keys.count("DOF_DIST")) {
        if (!(keys["DOF_DIST"].v.x > 0.0))
            return src_.error(*keys["DOF_DIST"].line, keys["DOF_DIST"].line->tokens[0], "must be > 0");
        put("FOCAL_DISTANCE", "DOF_DIST", keys["DOF_DIST"].v.x);
    }
    note("/Camera", l);
    camera_ = std::move(cam);
    return Status::success();
}

/// True when `token` names a mesh file Kiln imports.
bool is_mesh_path(const std::string& token) {
    const std::string ext = txt::upper(std::filesystem::path(token).extension().string());
    return ext == ".OBJ" || ext == ".GLTF" || ext == ".GLB" || ext == ".PLY";
}

/// The object type line: `cube`, `sphere`, a mesh file name (v0's `.obj` lines), or a mesh word
/// (`mesh`, `obj`, `model`, ...) optionally followed by the file on the same line.
Status Translator::object_type(const Line& line, Json& obj, const std::string& ptr, bool& mesh) {
    const std::string word = line.key();
    mesh = false;
    if (word == "CUBE" || word == "BOX" || word == "SPHERE") {
        obj["TYPE"] = word == "SPHERE" ? "sphere" : "cube";
        note(ptr + "/TYPE", line);
        return Status::success();
    }
    static const char* kMeshWords[] = {"MESH", "OBJ", "GLTF", "GLB", "PLY", "MODEL", "TRIMESH", "OBJMESH"};
    const bool mesh_word = std::find_if(std::begin(kMeshWords), std::end(kMeshWords),
                                        [&](const char* w) { return word == w; }) != std::end(kMeshWords);
    if (!mesh_word && !is_mesh_path(line.tokens[0]))
        return src_.unknown(line, line.tokens[0],
                            "unknown object type (expected cube, sphere, mesh or a .obj, .gltf, .glb or .ply file)");
    mesh = true;
    obj["TYPE"] = "mesh";
    note(ptr + "/TYPE", line);
    for (const std::string& t : line.tokens)
        if (is_mesh_path(t)) {
            KILN_TRY(src_.text(line, t, t));
            std::string p = t;
            std::replace(p.begin(), p.end(), '\\', '/');
            obj["FILE"] = p;
            note(ptr + "/FILE", line);
        }
    return Status::success();
}

/// `material <id>`: the id of a MATERIAL block, or -1 (meshes only: the file's own materials).
Status Translator::object_material(const Line& line, bool mesh, const std::string& ptr, Json& obj) {
    double id;
    if (line.tokens.size() < 2 || !txt::parse_number(line.tokens[1], id) ||
        (id != -1.0 && !is_index(id)))
        return src_.error(line, line.tokens[0], "expected material <id>");
    if (id < 0.0) {
        if (!mesh) return src_.error(line, line.tokens[0], "material -1 (the file's own) needs a mesh");
        return Status::success();
    }
    obj["MATERIAL"] = std::to_string(static_cast<int64_t>(id));
    note(ptr + "/MATERIAL", line);
    material_refs_.emplace_back(obj["MATERIAL"].get<std::string>(), &line);
    return Status::success();
}

Status Translator::object(size_t open, size_t end) {
    const Line& l = lines_[open];
    const std::string ptr = "/Objects/" + std::to_string(objects_.size());
    size_t i = open + 1;
    while (i < end && lines_[i].comment) ++i;
    if (i == end) return src_.error(l, l.tokens[0], "expected the object's type on the next line (cube, sphere, ...)");
    Json obj = Json::object();
    bool mesh = false;
    KILN_TRY(object_type(lines_[i], obj, ptr, mesh));
    if (!obj.contains("TYPE")) return Status::success(); // --lenient skipped an unknown type
    for (++i; i < end && lines_[i].comment;) ++i;
    // `mesh` then the file on a line of its own (a student habit).
    if (mesh && !obj.contains("FILE") && i < end && is_mesh_path(lines_[i].tokens[0])) {
        KILN_TRY(src_.text(lines_[i], lines_[i].tokens[0], lines_[i].tokens[0]));
        obj["FILE"] = lines_[i].tokens[0];
        note(ptr + "/FILE", lines_[i++]);
    }
    const Line* material_line = nullptr;
    std::vector<const Line*> body;
    KILN_TRY(select_frame(src_, lines_, i, end, l, options_.frame, body));
    for (const Line* line : body) {
        const std::string k = line->key();
        glm::dvec3 v;
        if (k == "MATERIAL") { // the course's place is right after the type; students moved it
            if (material_line) return src_.error(*line, line->tokens[0], "a second material line in this object");
            material_line = line;
            KILN_TRY(object_material(*line, mesh, ptr, obj));
            continue;
        }
        const char* json_key = k == "TRANS" || k == "TRANSLATE" || k == "TRANSLATION" ? "TRANS"
                             : k == "ROTAT" || k == "ROT" || k == "ROTATE" || k == "ROTATION" ? "ROTAT"
                             : k == "SCALE" ? "SCALE"
                             : (k == "FILE" || k == "PATH") && mesh ? "FILE" : nullptr;
        if (!json_key) {
            KILN_TRY(src_.unknown(*line, line->tokens[0], "unknown object key (expected TRANS, ROTAT or SCALE)"));
            continue;
        }
        if (obj.contains(json_key)) src_.warn(*line, line->tokens[0], "given twice in the object; this line wins");
        note(ptr + "/" + json_key, *line);
        if (json_key[0] == 'F') {
            std::string p;
            KILN_TRY(src_.rest(*line, p));
            std::replace(p.begin(), p.end(), '\\', '/');
            obj[json_key] = p;
            continue;
        }
        KILN_TRY(src_.vec3(*line, v));
        if (json_key[0] == 'S' && (v.x == 0.0 || v.y == 0.0 || v.z == 0.0))
            return src_.error(*line, line->tokens[0], "SCALE components must be non-zero");
        obj[json_key] = vec3_json(v);
    }
    if (!mesh && !material_line)
        return src_.error(l, l.tokens[0], "expected a 'material <id>' line after the object's type");
    if (mesh && !obj.contains("FILE"))
        return src_.error(lines_[open + 1].comment ? l : lines_[open + 1], l.tokens[0],
                          "a mesh object needs its file (on the type line, or a FILE line)");
    note(ptr, l);
    objects_.push_back(std::move(obj));
    return Status::success();
}

Status Translator::check_materials() {
    for (const auto& [name, line] : material_refs_)
        if (!materials_.contains(name))
            return src_.error(*line, line->tokens[0], "material " + name + " is not defined (the scene has " +
                                                          std::to_string(materials_.size()) + " MATERIAL blocks)");
    return Status::success();
}

} // namespace

bool looks_like_txt_scene(const std::string& text) {
    // Only the head matters; a JSON file's first token is '{'.
    for (const Line& l : txt::split_lines(text.substr(0, 4096))) {
        if (l.blank() || l.comment) continue;
        return txt::opens_block(l);
    }
    return false;
}

bool is_txt_scene_file(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::string head(4096, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<size_t>(in.gcount()));
    if (looks_like_txt_scene(head)) return true;
    const size_t first = head.find_first_not_of(" \t\r\n");
    const bool json_start = first != std::string::npos && (head[first] == '{' || head.compare(first, 3, "\xEF\xBB\xBF") == 0);
    return txt::upper(std::filesystem::path(path).extension().string()) == ".TXT" && !json_start;
}

Status translate_txt_scene(const std::string& text, const std::string& path, const TxtSceneOptions& options,
                           TxtTranslation& out) {
    out = TxtTranslation{};
    const Source src(path, options.lenient, out.warnings);
    const std::vector<Line> lines = txt::split_lines(text);
    Translator t(src, lines, options, out);
    return t.run();
}

} // namespace kiln::compiler
