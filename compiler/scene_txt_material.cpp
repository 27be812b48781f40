/// \file
/// Legacy MATERIAL blocks: the course's RGB / SPECEX / SPECRGB / REFL / REFR / REFRIOR /
/// EMITTANCE (and v0's SCATTER / ABSCOEFF / RSCTCOEFF), the students' TYPE, IOR, ROUGHNESS,
/// METALLIC, TEXTURE and NORMAL_MAP, mapped to one course-JSON material (docs/scene-format.md,
/// "Legacy .txt scenes").

#include "compiler/scene_txt_material.h"

#include <cmath>
#include <map>

namespace kiln::compiler::txt {

namespace {

using Json = nlohmann::ordered_json;

/// A key's value and the line it came from.
struct Field {
    const Line* line = nullptr;
    double v[3] = {0.0, 0.0, 0.0};
    std::string text;

    bool set() const { return line != nullptr; }
    Json vec3() const { return Json::array({v[0], v[1], v[2]}); }
};

/// Keys of the course's block and how many numbers each takes (0: a word or a path).
struct KeyInfo {
    const char* name;
    int count;
    bool course; ///< one of the course's lines (uses up a line of the block)
};

const KeyInfo* find_key(const std::string& key) {
    static const KeyInfo kKeys[] = {
        {"RGB", 3, true},         {"SPECEX", 1, true},     {"SPECRGB", 3, true},     {"REFL", 1, true},
        {"REFR", 1, true},        {"REFRIOR", 1, true},    {"SCATTER", 1, true},     {"ABSCOEFF", 3, true},
        {"RSCTCOEFF", 1, true},   {"EMITTANCE", 1, true},  {"TYPE", 0, false},       {"IOR", 1, false},
        {"ROUGHNESS", 1, false},  {"METALLIC", 1, false},  {"TEXTURE", 0, false},    {"NORMAL_MAP", 0, false},
        {"SSS", 1, false},        {"REFLECTIONODDS", 1, false},
    };
    // Spellings seen in student scenes and READMEs.
    static const std::map<std::string, std::string> kAliases = {
        {"SPECX", "SPECEX"}, {"NORMALMAP", "NORMAL_MAP"}, {"NORMAL", "NORMAL_MAP"}, {"BUMP", "NORMAL_MAP"},
        {"METALNESS", "METALLIC"}, {"EMISSION", "EMITTANCE"},
    };
    const auto alias = kAliases.find(key);
    const std::string& name = alias == kAliases.end() ? key : alias->second;
    for (const KeyInfo& k : kKeys)
        if (name == k.name) return &k;
    return nullptr;
}

/// Every field of one block, by canonical key.
using Fields = std::map<std::string, Field>;

Status read_field(const Source& src, const Line& line, const KeyInfo& key, Fields& fields) {
    Field f;
    f.line = &line;
    if (key.count == 0) KILN_TRY(src.rest(line, f.text));
    else KILN_TRY(src.numbers(line, static_cast<size_t>(key.count), f.v));
    if (fields.count(key.name)) src.warn(line, line.tokens[0], "given twice in this material; this line wins");
    fields[key.name] = f;
    return Status::success();
}

/// Reads the block's lines into `fields`, counting the course's lines as its loader did.
Status read_fields(const Source& src, const Block& block, size_t course_lines, Fields& fields) {
    size_t used = 0;          // course lines read so far (comments and stray lines included)
    const Line* filler = nullptr; // the first comment or stray line, named when a key is dropped
    for (size_t i = block.open + 1; i < block.end; ++i) {
        const Line& line = block.lines[i];
        const KeyInfo* key = line.comment ? nullptr : find_key(line.key());
        if (key && !key->course) {
            KILN_TRY(read_field(src, line, *key, fields));
            continue;
        }
        if (used++ >= course_lines) {
            if (line.comment) continue;
            // The course's loader read it as a top-level line and ignored it: a student's loader
            // may have read it, so an unknown key is refused as anywhere else.
            if (!key) {
                KILN_TRY(src.unknown(line, line.tokens[0], "unknown material key"));
                continue;
            }
            src.warn(line, line.tokens[0],
                     "ignored, as the course's loader ignored it: it read only the " + std::to_string(course_lines) +
                         " lines after MATERIAL" +
                         (filler ? " and line " + std::to_string(filler->number) + " used one of them up" : ""));
            continue;
        }
        if (key) {
            KILN_TRY(read_field(src, line, *key, fields));
            continue;
        }
        if (!filler) filler = &line;
        if (!line.comment) KILN_TRY(src.unknown(line, line.tokens[0], "unknown material key"));
    }
    return Status::success();
}

Status check_non_negative(const Source& src, const Field& f, int count) {
    for (int i = 0; i < count; ++i)
        if (f.v[i] < 0.0) return src.error(*f.line, f.line->tokens[0], "must be >= 0, got " + f.line->tokens[i + 1]);
    return Status::success();
}

Status check_unit(const Source& src, const Field& f) {
    if (f.v[0] < 0.0 || f.v[0] > 1.0)
        return src.error(*f.line, f.line->tokens[0], "must be in [0, 1], got " + f.line->tokens[1]);
    return Status::success();
}

/// The student TYPE word as a Kiln material type ("" when unknown).
std::string type_from_word(const std::string& word) {
    static const std::map<std::string, std::string> kTypes = {
        {"DIFFUSE", "Diffuse"},         {"LAMBERT", "Diffuse"},         {"LAMBERTIAN", "Diffuse"},
        {"EMITTING", "Emitting"},       {"EMISSIVE", "Emitting"},       {"LIGHT", "Emitting"},
        {"EMITTER", "Emitting"},        {"SPECULAR", "Specular"},       {"MIRROR", "Specular"},
        {"REFLECTIVE", "Specular"},     {"TRANSMISSIVE", "Transmissive"}, {"REFRACTIVE", "Transmissive"},
        {"DIELECTRIC", "Dielectric"},   {"GLASS", "Dielectric"},        {"FRESNEL", "Dielectric"},
        {"PBR", "Pbr"},                 {"METAL", "Pbr"},               {"MICROFACET", "Pbr"},
        {"GGX", "Pbr"},
    };
    const auto it = kTypes.find(upper(word));
    return it == kTypes.end() ? std::string() : it->second;
}

/// Beckmann roughness matching a Phong exponent n, alpha = sqrt(2 / (n + 2)) (Walter, Marschner,
/// Li and Torrance, "Microfacet Models for Refraction through Rough Surfaces", 2007), as Kiln's
/// perceptual ROUGHNESS (alpha = ROUGHNESS^2).
double roughness_from_phong(double exponent) { return std::pow(2.0 / (exponent + 2.0), 0.25); }

/// What the material is, from the course's flags or the student's TYPE line.
struct Choice {
    std::string type;
    const Field* color = nullptr; ///< RGB or SPECRGB
    const Line* why = nullptr;    ///< the line that decided the type
};

Status choose_type(const Source& src, const Line& open, Fields& f, Choice& c) {
    const auto on = [&](const char* k) { return f[k].set() && f[k].v[0] > 0.0; };
    c.color = &f["RGB"];
    c.why = &open;
    if (f["TYPE"].set()) {
        c.why = f["TYPE"].line;
        c.type = type_from_word(f["TYPE"].text);
        if (c.type.empty())
            return src.error(*c.why, c.why->tokens[0],
                             "unknown material TYPE '" + f["TYPE"].text +
                                 "' (expected diffuse, emitting, specular, transmissive, dielectric or pbr)");
        return Status::success();
    }
    if (on("EMITTANCE")) {
        c.type = "Emitting";
        c.why = f["EMITTANCE"].line;
    } else if (on("REFR")) {
        // REFL and REFR together: the Fresnel mix of both; REFR alone: refraction only.
        c.type = on("REFL") || (f["ROUGHNESS"].set() && f["ROUGHNESS"].v[0] > 0.0) ? "Dielectric" : "Transmissive";
        c.why = f["REFR"].line;
        c.color = &f["SPECRGB"];
    } else if (on("REFL")) {
        const bool glossy = on("SPECEX") || f["ROUGHNESS"].set() || f["METALLIC"].set();
        c.type = glossy ? "Pbr" : "Specular";
        c.why = f["REFL"].line;
        c.color = &f["SPECRGB"];
        if (f["REFL"].v[0] != 1.0)
            src.warn(*c.why, c.why->tokens[0], "Kiln has no partial mirror: REFL " + c.why->tokens[1] +
                                                   " is read as 1 (a mirror tinted by SPECRGB)");
    } else if (f["METALLIC"].set() || f["ROUGHNESS"].set()) {
        c.type = "Pbr";
        c.why = f["METALLIC"].set() ? f["METALLIC"].line : f["ROUGHNESS"].line;
    } else {
        c.type = "Diffuse";
    }
    if (!c.color->set()) c.color = &f["RGB"];
    return Status::success();
}

void warn_ignored(const Source& src, Fields& f) {
    const Field& scatter = f["SCATTER"].set() ? f["SCATTER"] : f["SSS"];
    if (scatter.set() && scatter.v[0] > 0.0)
        src.warn(*scatter.line, scatter.line->tokens[0],
                 "subsurface scattering (SCATTER, ABSCOEFF, RSCTCOEFF) is not implemented; ignored");
    for (const char* k : {"TEXTURE", "NORMAL_MAP"}) {
        const Field& t = f[k];
        const std::string word = upper(t.text);
        if (!t.set() || word == "NULL" || word == "NONE" || word == "0") continue;
        src.warn(*t.line, t.line->tokens[0],
                 "'" + t.text + "' ignored: course-dialect materials carry no textures (the surface uses RGB)");
    }
}

} // namespace

Status read_material(const Source& src, const Block& block, size_t course_lines, const std::string& pointer,
                     Json& out, SourceMap& sources) {
    const Line& open = block.lines[block.open];
    Fields f;
    KILN_TRY(read_fields(src, block, course_lines, f));
    if (!f["RGB"].set()) return src.error(open, open.tokens[0], "the material has no RGB line");
    for (const char* k : {"RGB", "SPECRGB"})
        if (f[k].set()) KILN_TRY(check_non_negative(src, f[k], 3));
    for (const char* k : {"EMITTANCE", "SPECEX"})
        if (f[k].set()) KILN_TRY(check_non_negative(src, f[k], 1));
    for (const char* k : {"ROUGHNESS", "METALLIC", "REFLECTIONODDS"})
        if (f[k].set()) KILN_TRY(check_unit(src, f[k]));

    Choice c;
    KILN_TRY(choose_type(src, open, f, c));
    warn_ignored(src, f);
    const auto note = [&](const char* key, const Line& line) {
        sources.emplace_back(pointer + "/" + key, src.where(line, line.tokens[0]));
    };
    out = Json::object();
    out["TYPE"] = c.type;
    note("TYPE", *c.why);
    out["RGB"] = c.color->vec3();
    note("RGB", *c.color->line);
    if (f["EMITTANCE"].set() && (f["EMITTANCE"].v[0] > 0.0 || c.type == "Emitting")) {
        out["EMITTANCE"] = f["EMITTANCE"].v[0];
        note("EMITTANCE", *f["EMITTANCE"].line);
    } else if (c.type == "Emitting") {
        return src.error(*c.why, c.why->tokens[0], "an emitting material needs an EMITTANCE line");
    }
    const Field& ior = f["IOR"].set() ? f["IOR"] : f["REFRIOR"];
    const bool refracts = c.type == "Transmissive" || c.type == "Dielectric";
    if (ior.set() && ior.v[0] > 0.0) {
        out["IOR"] = ior.v[0];
        note("IOR", *ior.line);
    } else if (ior.set() && f["IOR"].set()) {
        return src.error(*ior.line, ior.line->tokens[0], "the index of refraction must be > 0, got " + ior.line->tokens[1]);
    } else if (refracts) {
        // The course's loader took REFRIOR 0 (or none) and refracted with it; Kiln needs an index.
        const Line& at = ior.set() ? *ior.line : *c.why;
        src.warn(at, at.tokens[0], "a refractive material needs an index of refraction > 0: Kiln uses 1.5");
    }
    if (f["ROUGHNESS"].set()) {
        out["ROUGHNESS"] = f["ROUGHNESS"].v[0];
        note("ROUGHNESS", *f["ROUGHNESS"].line);
    } else if (c.type == "Pbr" && f["SPECEX"].set() && f["SPECEX"].v[0] > 0.0) {
        out["ROUGHNESS"] = roughness_from_phong(f["SPECEX"].v[0]);
        note("ROUGHNESS", *f["SPECEX"].line);
    }
    if (f["METALLIC"].set()) {
        out["METALLIC"] = f["METALLIC"].v[0];
        note("METALLIC", *f["METALLIC"].line);
    } else if (c.type == "Pbr" && f["REFL"].set() && f["REFL"].v[0] > 0.0 && !f["TYPE"].set()) {
        out["METALLIC"] = 1.0; // a glossy mirror: a metal tinted by SPECRGB
    }
    if (f["REFLECTIONODDS"].set()) {
        out["REFLECTIONODDS"] = f["REFLECTIONODDS"].v[0];
        note("REFLECTIONODDS", *f["REFLECTIONODDS"].line);
    }
    return Status::success();
}

} // namespace kiln::compiler::txt
