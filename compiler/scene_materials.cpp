/// \file
/// Course-dialect materials and the aliases students' loaders accept (docs/scene-format.md lists
/// every one and where it came from).

#include "compiler/scene_materials.h"

#include "compiler/mesh_builder.h"

#include <cctype>
#include <cmath>
#include <cstdio>
#include <vector>

namespace kiln::compiler {

namespace {

using format::MaterialType;
using json::Context;
using json::Json;
using json::ObjectReader;

/// How a TYPE name is read. Conductor is Kiln's Pbr with metallic 1 (colour from RGB or ETA/K).
enum class Family { Diffuse, Emitting, Specular, Transmissive, Dielectric, Pbr, Conductor };

struct TypeName {
    const char* squashed; ///< lower case, letters and digits only
    Family family;
    bool kiln;            ///< one of Kiln's own six TYPEs (no mapping warning)
};

/// Kiln's TYPEs, then the names found in CIS 565 student scenes and loaders (2024-25) and the
/// generic renderer names they borrow (pbrt/Mitsuba: conductor, roughconductor, plastic).
constexpr TypeName kTypeNames[] = {
    {"diffuse", Family::Diffuse, true},        {"emitting", Family::Emitting, true},
    {"specular", Family::Specular, true},      {"transmissive", Family::Transmissive, true},
    {"dielectric", Family::Dielectric, true},  {"pbr", Family::Pbr, true},
    {"lambert", Family::Diffuse, false},       {"lambertian", Family::Diffuse, false},
    {"matte", Family::Diffuse, false},         {"emissive", Family::Emitting, false},
    {"emission", Family::Emitting, false},     {"emitter", Family::Emitting, false},
    {"light", Family::Emitting, false},        {"arealight", Family::Emitting, false},
    {"diffuselight", Family::Emitting, false}, {"mirror", Family::Specular, false},
    {"reflect", Family::Specular, false},      {"reflective", Family::Specular, false},
    {"reflection", Family::Specular, false},   {"perfectspecular", Family::Specular, false},
    {"purereflection", Family::Specular, false}, {"perfectreflection", Family::Specular, false},
    {"perfectmirror", Family::Specular, false}, {"specularreflection", Family::Specular, false},
    {"speculartransmissive", Family::Transmissive, false},
    {"speculartransmission", Family::Transmissive, false},
    {"glass", Family::Dielectric, false},      {"refractive", Family::Dielectric, false},
    {"refract", Family::Dielectric, false},    {"refraction", Family::Dielectric, false},
    {"transmission", Family::Dielectric, false}, {"transparent", Family::Dielectric, false},
    {"roughglass", Family::Dielectric, false}, {"roughdielectric", Family::Dielectric, false},
    {"microfacet", Family::Pbr, false},        {"microfacetpbr", Family::Pbr, false},
    {"disney", Family::Pbr, false},            {"principled", Family::Pbr, false},
    {"principledbsdf", Family::Pbr, false},    {"ggx", Family::Pbr, false},
    {"cooktorrance", Family::Pbr, false},      {"plastic", Family::Pbr, false},
    {"metal", Family::Conductor, false},       {"metallic", Family::Conductor, false},
    {"conductor", Family::Conductor, false},   {"roughconductor", Family::Conductor, false},
};

/// "Perfect_Specular", "perfect specular" and "PERFECTSPECULAR" all read "perfectspecular".
std::string squash(const std::string& s) {
    std::string out;
    for (unsigned char c : s)
        if (std::isalnum(c)) out += static_cast<char>(std::tolower(c));
    return out;
}

const TypeName* find_type(const std::string& written) {
    const std::string key = squash(written);
    for (const TypeName& t : kTypeNames)
        if (key == t.squashed) return &t;
    return nullptr;
}

MaterialType kiln_type(Family f) {
    switch (f) {
    case Family::Diffuse: return MaterialType::Diffuse;
    case Family::Emitting: return MaterialType::Emitting;
    case Family::Specular: return MaterialType::Specular;
    case Family::Transmissive: return MaterialType::Transmissive;
    case Family::Dielectric: return MaterialType::Dielectric;
    case Family::Pbr:
    case Family::Conductor: break;
    }
    return MaterialType::Pbr;
}

const char* type_label(MaterialType t) {
    switch (t) {
    case MaterialType::Diffuse: return "Diffuse";
    case MaterialType::Emitting: return "Emitting";
    case MaterialType::Specular: return "Specular";
    case MaterialType::Transmissive: return "Transmissive";
    case MaterialType::Dielectric: return "Dielectric";
    default: break;
    }
    return "Pbr";
}

std::string number_text(float v) {
    char buf[32];
    std::snprintf(buf, sizeof(buf), "%g", static_cast<double>(v));
    return buf;
}

/// The spellings of each parameter; the first is Kiln's own.
constexpr std::initializer_list<const char*> kColorKeys = {"RGB", "COLOR", "COLOUR", "ALBEDO", "BASE_COLOR",
                                                           "BASECOLOR", "KD"};
constexpr std::initializer_list<const char*> kSpecKeys = {"SPEC_RGB", "SPECRGB", "SPECULAR_RGB", "SPECULAR_COLOR",
                                                          "SPECULARCOLOR", "SPEC_COLOR", "KS"};
constexpr std::initializer_list<const char*> kEmittanceKeys = {"EMITTANCE", "INTENSITY", "STRENGTH",
                                                               "EMISSION_STRENGTH", "EMISSIVE_STRENGTH"};
constexpr std::initializer_list<const char*> kEmissionKeys = {"EMISSION", "EMISSIVE", "EMISSION_RGB",
                                                              "EMISSION_COLOR", "EMISSIVE_COLOR"};
constexpr std::initializer_list<const char*> kIorKeys = {"IOR", "INDEX_OF_REFRACTION", "INDEXOFREFRACTION", "ETA",
                                                         "REFRACTION_INDEX", "REFRACTIVE_INDEX", "REFRACTIONINDEX",
                                                         "REFRACTION"};
constexpr std::initializer_list<const char*> kRoughnessKeys = {"ROUGHNESS", "ROUGH"};
constexpr std::initializer_list<const char*> kMetallicKeys = {"METALLIC", "METALNESS", "METALLICITY", "METAL"};
constexpr std::initializer_list<const char*> kTransmissionKeys = {"TRANSMISSIVE", "TRANSMISSION", "TRANSPARENCY"};
constexpr std::initializer_list<const char*> kReflectFlagKeys = {"REFLECTIVE", "HAS_REFLECTIVE", "HASREFLECTIVE",
                                                                 "REFL"};
constexpr std::initializer_list<const char*> kRefractFlagKeys = {"REFRACTIVE", "HAS_REFRACTIVE", "HASREFRACTIVE",
                                                                 "REFR"};
/// Disney / layered features Kiln's materials do not have: any non-zero value changes the look.
constexpr const char* kUnsupportedFeatures[] = {"THIN", "CLEARCOAT", "SUBSURFACE", "SHEEN", "SHEEN_TINT",
                                                "ANISOTROPIC", "ANISOTROPY", "SPECULAR_TINT", "SPECTRANS"};
/// Read and dropped without comment: they only matter with a feature above.
constexpr const char* kInertKeys[] = {"CLEARCOAT_GLOSS", "CLEARCOATGLOSS", "CLEARCOAT_ROUGHNESS"};

/// State of one material read: the reader, the mapping notes for the warning, and the first
/// reason the material cannot be rendered faithfully.
struct MaterialReading {
    const Context& ctx;
    ObjectReader r;
    std::vector<std::string> notes;
    std::string unfaithful;

    /// find() that notes an alias spelling (`what` from "KEY").
    Status find(std::initializer_list<const char*> names, const char* what, const Json*& f, std::string& p) {
        KILN_TRY(r.find(names, f, p));
        if (f && !json::iequals(r.last_key(), *names.begin()))
            notes.push_back(std::string(what) + " from \"" + r.last_key() + "\"");
        return Status::success();
    }
    void refuse(const std::string& reason) {
        if (unfaithful.empty()) unfaithful = reason;
    }
};

/// A number or a boolean (students write flags both ways).
Status read_flag(const Context& ctx, const Json& v, const std::string& p, float& out) {
    if (v.is_boolean()) {
        out = v.get<bool>() ? 1.0f : 0.0f;
        return Status::success();
    }
    return json::read_float(ctx, v, p, out);
}

Status read_color(const Context& ctx, const Json& v, const std::string& p, glm::vec3& out) {
    KILN_TRY(json::read_vec3(ctx, v, p, out));
    if (out.x < 0.0f || out.y < 0.0f || out.z < 0.0f) return ctx.error(p, "colour components must be >= 0");
    return Status::success();
}

bool is_white(const glm::vec3& c) {
    return std::fabs(c.x - 1.0f) < 1e-3f && std::fabs(c.y - 1.0f) < 1e-3f && std::fabs(c.z - 1.0f) < 1e-3f;
}

/// Normal-incidence reflectance of a conductor with complex index eta + i k (per channel).
glm::vec3 conductor_f0(const glm::vec3& eta, const glm::vec3& k) {
    const glm::vec3 k2 = k * k;
    return ((eta - 1.0f) * (eta - 1.0f) + k2) / ((eta + 1.0f) * (eta + 1.0f) + k2);
}

struct Params {
    const Json* color = nullptr;
    std::string color_p;
    const Json* spec = nullptr;
    std::string spec_p;
    std::string spec_key; ///< as written
    glm::vec3 rgb{1.0f};
    bool have_rgb = false;
    glm::vec3 spec_rgb{1.0f};
    bool have_spec = false;
    float emittance = 0.0f;
    bool have_emittance = false;
    glm::vec3 emission_rgb{0.0f};
    bool have_emission_rgb = false;
    float reflect_flag = -1.0f; ///< -1: not given
    float refract_flag = -1.0f;
    std::string reflect_key, refract_key; ///< as written
    float transmission = -1.0f;
    float metallic = -1.0f;
    float roughness = -1.0f;
    float ior = -1.0f;
    glm::vec3 eta{0.0f}, k{0.0f};
    bool have_eta_k = false;
};

Status read_colors(MaterialReading& m, Params& q) {
    const Context& ctx = m.ctx;
    KILN_TRY(m.find(kColorKeys, "colour", q.color, q.color_p));
    if (q.color) {
        KILN_TRY(read_color(ctx, *q.color, q.color_p, q.rgb));
        q.have_rgb = true;
    }
    KILN_TRY(m.r.find(kSpecKeys, q.spec, q.spec_p));
    if (q.spec) {
        KILN_TRY(read_color(ctx, *q.spec, q.spec_p, q.spec_rgb));
        q.have_spec = true;
        q.spec_key = m.r.last_key();
    }
    return Status::success();
}

Status read_emission(MaterialReading& m, Params& q) {
    const Json* f;
    std::string p;
    KILN_TRY(m.find(kEmittanceKeys, "EMITTANCE", f, p));
    if (f) {
        KILN_TRY(json::read_float(m.ctx, *f, p, q.emittance));
        q.have_emittance = true;
    }
    KILN_TRY(m.r.find(kEmissionKeys, f, p));
    if (f && f->is_array()) {
        KILN_TRY(read_color(m.ctx, *f, p, q.emission_rgb));
        q.have_emission_rgb = true;
        m.notes.push_back("emitted colour from \"" + m.r.last_key() + "\"");
    } else if (f) {
        if (q.have_emittance) return m.ctx.error(p, "EMITTANCE is given twice (\"" + m.r.last_key() + "\" too)");
        KILN_TRY(json::read_float(m.ctx, *f, p, q.emittance));
        q.have_emittance = true;
        m.notes.push_back("EMITTANCE from \"" + m.r.last_key() + "\"");
    }
    if (q.have_emittance && q.emittance < 0.0f) return m.ctx.error(p, "EMITTANCE must be >= 0, got " + f->dump());
    return Status::success();
}

Status read_unit(MaterialReading& m, std::initializer_list<const char*> names, const char* what, float& out) {
    const Json* f;
    std::string p;
    KILN_TRY(m.find(names, what, f, p));
    if (!f) return Status::success();
    KILN_TRY(read_flag(m.ctx, *f, p, out));
    if (out < 0.0f || out > 1.0f) return m.ctx.error(p, std::string(what) + " must be in [0, 1], got " + f->dump());
    return Status::success();
}

Status read_surface(MaterialReading& m, Family family, Params& q) {
    const Context& ctx = m.ctx;
    const Json* f;
    std::string p;
    KILN_TRY(m.r.find(kIorKeys, f, p));
    if (f && f->is_array() && family == Family::Conductor) {
        KILN_TRY(json::read_vec3(ctx, *f, p, q.eta));
        const Json* kf;
        std::string kp;
        KILN_TRY(m.r.find({"K", "KAPPA", "EXTINCTION"}, kf, kp));
        if (kf) KILN_TRY(json::read_vec3(ctx, *kf, kp, q.k));
        q.have_eta_k = true;
        m.notes.push_back("colour from the normal-incidence reflectance of \"" + m.r.last_key() + "\"/K");
    } else if (f) {
        const std::string key = m.r.last_key();
        KILN_TRY(json::read_float(ctx, *f, p, q.ior));
        if (!(q.ior > 0.0f)) return ctx.error(p, "IOR must be > 0, got " + f->dump());
        if (!json::iequals(key, "IOR")) m.notes.push_back("IOR " + number_text(q.ior) + " from \"" + key + "\"");
    }
    KILN_TRY(read_unit(m, kRoughnessKeys, "ROUGHNESS", q.roughness));
    KILN_TRY(m.r.find({"ALPHA"}, f, p));
    if (f) {
        if (q.roughness >= 0.0f) return ctx.error(p, "give ROUGHNESS or ALPHA, not both");
        float alpha = 0.0f;
        KILN_TRY(json::read_float(ctx, *f, p, alpha));
        if (alpha < 0.0f || alpha > 1.0f) return ctx.error(p, "ALPHA must be in [0, 1], got " + f->dump());
        q.roughness = std::sqrt(alpha); // Kiln's GGX alpha is roughness^2 (runtime/core/microfacet.h)
        m.notes.push_back("ROUGHNESS " + number_text(q.roughness) + " from \"ALPHA\" " + number_text(alpha) +
                          " (alpha = roughness^2)");
    }
    KILN_TRY(read_unit(m, kMetallicKeys, "METALLIC", q.metallic));
    KILN_TRY(read_unit(m, kTransmissionKeys, "TRANSMISSIVE", q.transmission));
    // Flags are named as written in the mapping note, not as an alias of one spelling.
    const size_t notes = m.notes.size();
    KILN_TRY(read_unit(m, kReflectFlagKeys, "REFLECTIVE", q.reflect_flag));
    if (q.reflect_flag >= 0.0f) q.reflect_key = m.r.last_key();
    KILN_TRY(read_unit(m, kRefractFlagKeys, "REFRACTIVE", q.refract_flag));
    if (q.refract_flag >= 0.0f) q.refract_key = m.r.last_key();
    m.notes.resize(notes);
    for (const char* name : kUnsupportedFeatures) {
        KILN_TRY(m.r.find({name}, f, p));
        float v = 0.0f;
        if (f && (f->is_number() || f->is_boolean())) KILN_TRY(read_flag(ctx, *f, p, v));
        if (v != 0.0f) m.refuse(std::string(name) + " " + f->dump() + " (Kiln's materials have no such lobe)");
    }
    for (const char* name : kInertKeys) KILN_TRY(m.r.find({name}, f, p));
    return Status::success();
}

bool is_fraction(float flag) { return flag > 0.0f && flag < 1.0f; }

/// The Kiln type after the flags students add to a TYPE (a Specular with HAS_REFRACTIVE 1 is glass).
MaterialType resolve_type(MaterialReading& m, Family family, const Params& q) {
    MaterialType type = kiln_type(family);
    if (is_fraction(q.reflect_flag) || is_fraction(q.refract_flag))
        m.refuse("REFLECTIVE/REFRACTIVE fractions mix lobes; a Kiln material has one");
    const bool opaque = family == Family::Diffuse || family == Family::Specular;
    if (opaque && (q.refract_flag == 1.0f || (family == Family::Specular && q.transmission == 1.0f))) {
        m.notes.push_back(q.refract_flag == 1.0f ? q.refract_key + " 1" : "TRANSMISSION 1");
        return MaterialType::Dielectric;
    }
    if (family == Family::Specular && is_fraction(q.transmission))
        m.refuse("TRANSMISSION " + number_text(q.transmission) + " on a mirror mixes lobes");
    if (family == Family::Specular && q.have_spec && q.have_rgb && q.spec_rgb == glm::vec3(0.0f) &&
        q.rgb != glm::vec3(0.0f)) {
        m.notes.push_back("\"" + q.spec_key + "\" black: a diffuse surface of RGB");
        return MaterialType::Diffuse;
    }
    if (family == Family::Diffuse && q.reflect_flag == 1.0f) {
        m.notes.push_back(q.reflect_key + " 1");
        return MaterialType::Specular;
    }
    const bool pbr_alias = family == Family::Conductor || family == Family::Pbr;
    if (pbr_alias && q.transmission > 0.0f) {
        if (q.transmission == 1.0f && q.metallic < 0.5f) {
            m.notes.push_back("TRANSMISSION 1");
            return MaterialType::Dielectric;
        }
        if (family != Family::Pbr || q.transmission < 1.0f)
            m.refuse("TRANSMISSION " + number_text(q.transmission) + " on a metal-roughness material");
    }
    return type;
}

/// The colour the material shows, by type: a mirror or glass reads its specular colour.
Status resolve_color(MaterialReading& m, MaterialType type, Family family, const Params& q, glm::vec3& out) {
    const bool tint = type == MaterialType::Specular || type == MaterialType::Transmissive ||
                      type == MaterialType::Dielectric;
    if (tint && q.have_spec) {
        if (q.have_rgb && q.rgb != q.spec_rgb && q.rgb != glm::vec3(0.0f) && q.spec_rgb != glm::vec3(0.0f))
            m.refuse("\"" + q.spec_key + "\" and a different RGB on one " + type_label(type) +
                     " (Kiln's has one colour)");
        if (!q.have_rgb || q.rgb == glm::vec3(0.0f)) m.notes.push_back("colour from \"" + q.spec_key + "\"");
        out = q.spec_rgb;
        return Status::success();
    }
    if (q.have_rgb) {
        out = q.rgb;
        if (type == MaterialType::Pbr && q.have_spec && !is_white(q.spec_rgb))
            m.refuse("a tinted specular colour on a metal-roughness material (Kiln's non-metal specular is white)");
        return Status::success();
    }
    if (type == MaterialType::Pbr && q.have_eta_k) {
        out = conductor_f0(q.eta, q.k);
        return Status::success();
    }
    if (type == MaterialType::Pbr && q.have_spec && family == Family::Conductor) {
        out = q.spec_rgb;
        return Status::success();
    }
    if (type == MaterialType::Emitting && q.have_emission_rgb) {
        out = q.emission_rgb;
        return Status::success();
    }
    // Mirrors and glass without any colour key are white: their authors' loaders never read one.
    if (tint) {
        out = glm::vec3(1.0f);
        return Status::success();
    }
    return m.ctx.error(m.r.pointer(), "missing required key \"RGB\" (the material's colour)");
}

format::Material build(MaterialType type, Family family, const Params& q,
                       const glm::vec3& rgb) {
    format::Material out = make_material(type, rgb);
    if (type == MaterialType::Pbr) out.roughness = 0.5f; // Kiln's documented default for Pbr
    if (q.roughness >= 0.0f) out.roughness = q.roughness;
    if (q.metallic >= 0.0f) out.metallic = q.metallic;
    else if (family == Family::Conductor) out.metallic = 1.0f;
    if (q.ior > 0.0f) out.ior = q.ior;
    if (q.transmission >= 0.0f && type != MaterialType::Dielectric) out.transmission = q.transmission;
    const glm::vec3 emitted = q.have_emission_rgb ? q.emission_rgb : rgb;
    const float scale = q.have_emittance ? q.emittance : 1.0f;
    if (type == MaterialType::Emitting || (q.have_emittance && q.emittance > 0.0f) || q.have_emission_rgb)
        for (int i = 0; i < 3; ++i) out.emission[i] = emitted[i] * scale;
    return out;
}

Status read_odds(MaterialReading& m, format::Material& out) {
    const Json* f;
    std::string p;
    KILN_TRY(m.r.find({"REFLECTIONODDS"}, f, p));
    if (!f) return Status::success();
    KILN_TRY(json::read_float(m.ctx, *f, p, out.reflection_odds));
    if (out.reflection_odds < 0.0f || out.reflection_odds > 1.0f)
        return m.ctx.error(p, "REFLECTIONODDS must be in [0, 1], got " + f->dump());
    return Status::success();
}

std::string join(const std::vector<std::string>& parts) {
    std::string s;
    for (const std::string& p : parts) s += (s.empty() ? "" : ", ") + p;
    return s;
}

} // namespace

Status read_course_material(const Context& ctx, const Json& v, const std::string& ptr, bool lenient,
                            format::Material& out) {
    if (!v.is_object()) return ctx.error(ptr, "expected a material object, got " + json::type_name(v));
    MaterialReading m{ctx, ObjectReader(ctx, v, ptr), {}, {}};
    const Json* f;
    std::string type_p;
    KILN_TRY(m.r.find({"TYPE"}, f, type_p));
    if (!f && lenient) { // the course loader's `p["TYPE"] == ...` matches nothing: a black material
        ctx.warn(ptr, "no TYPE; --lenient: rendered black, as the course's loader does");
        out = make_material(MaterialType::Diffuse, glm::vec3(0.0f));
        return Status::success();
    }
    if (!f) return ctx.error(ptr, "missing required key \"TYPE\" (--lenient renders it black, as the course's loader does)");
    std::string type_s;
    KILN_TRY(json::read_string(ctx, *f, type_p, type_s));
    const TypeName* name = find_type(type_s);
    Params q;
    MaterialType type = MaterialType::Diffuse;
    if (!name) {
        m.refuse("unknown material TYPE \"" + type_s +
                 "\" (Kiln reads Diffuse, Emitting, Specular, Transmissive, Dielectric, Pbr and the aliases in "
                 "docs/scene-format.md)");
    } else {
        KILN_TRY(read_colors(m, q));
        KILN_TRY(read_emission(m, q));
        KILN_TRY(read_surface(m, name->family, q));
        type = resolve_type(m, name->family, q);
    }
    glm::vec3 rgb(0.0f);
    if (name) KILN_TRY(resolve_color(m, type, name->family, q, rgb));
    if (!m.unfaithful.empty()) {
        if (!lenient)
            return ctx.error(name ? ptr : type_p, m.unfaithful +
                                                      "; Kiln cannot render it as its author's loader does "
                                                      "(--lenient renders it black, as the course's loader does)");
        ctx.warn(ptr, m.unfaithful + "; --lenient: rendered black, as the course's loader does");
        out = make_material(MaterialType::Diffuse, glm::vec3(0.0f));
        return Status::success();
    }
    if (type == MaterialType::Emitting && !q.have_emittance && !q.have_emission_rgb)
        return ctx.error(ptr, "missing required key \"EMITTANCE\"");
    if (type == MaterialType::Emitting && q.have_emittance && q.emittance == 0.0f)
        ctx.warn(ptr, "Emitting material with EMITTANCE 0");
    if (type != MaterialType::Emitting && (rgb.x > 1.0f || rgb.y > 1.0f || rgb.z > 1.0f))
        ctx.warn(q.color ? q.color_p : ptr, "RGB above 1 on a non-emitting material reflects more light than it receives");
    out = build(type, name->family, q, rgb);
    for (const float e : out.emission)
        if (!std::isfinite(e))
            return ctx.error(ptr, "the emitted radiance (colour x EMITTANCE) does not fit a 32-bit float");
    KILN_TRY(read_odds(m, out));
    if (!name->kiln || kiln_type(name->family) != type || !m.notes.empty()) {
        const std::string head = name->kiln && kiln_type(name->family) == type
                                     ? std::string("read as ")
                                     : "TYPE \"" + type_s + "\" read as ";
        ctx.warn(ptr, head + type_label(type) + (m.notes.empty() ? "" : " (" + join(m.notes) + ")"));
    }
    m.r.warn_unknown();
    return Status::success();
}

} // namespace kiln::compiler
