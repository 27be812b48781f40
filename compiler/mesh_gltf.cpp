/// \file
/// glTF 2.0 import (.gltf with external or data-URI buffers, .glb) through tinygltf: the default
/// scene's node hierarchy, TRIANGLES / TRIANGLE_STRIP / TRIANGLE_FAN primitives, metal-roughness
/// materials with their textures (compiler/gltf_textures.h: images decoded by OpenImageIO, not tinygltf),
/// TEXCOORD_0 and, for materials that read it, TEXCOORD_1.

#include "compiler/gltf_accessor.h"
#include "compiler/gltf_geometry.h"
#include "compiler/gltf_textures.h"
#include "compiler/instancing.h"
#include "compiler/mesh_builder.h"
#include "compiler/mesh_import.h"

#include <glm/gtc/quaternion.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>

#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace kiln::compiler {

namespace {

/// Extensions whose data Kiln reads (or, for KHR_mesh_quantization, needs no special code for).
bool extension_supported(const std::string& name) {
    return name == "KHR_mesh_quantization" || name == "EXT_mesh_gpu_instancing" || name == "KHR_materials_emissive_strength" ||
           name == "KHR_materials_ior" || name == "KHR_materials_transmission" || name == "KHR_texture_transform";
}

/// extensionsRequired / extensionsUsed straight from the JSON (the GLB JSON chunk for .glb), checked
/// before tinygltf runs so an unsupported required extension gives its own clear error.
Status check_extensions(const std::string& path, bool binary, SceneIR& out) {
    std::ifstream f(path, std::ios::binary);
    std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    std::string json_text;
    if (binary) {
        if (data.size() < 20) return Status::error(path + ": GLB file too short");
        uint32_t chunk_len = 0, chunk_type = 0;
        std::memcpy(&chunk_len, data.data() + 12, 4);
        std::memcpy(&chunk_type, data.data() + 16, 4);
        if (chunk_type != 0x4E4F534Au || chunk_len > data.size() - 20)
            return Status::error(path + ": GLB first chunk is not a valid JSON chunk");
        json_text = data.substr(20, chunk_len);
    } else {
        json_text = std::move(data);
    }
    const nlohmann::json j = nlohmann::json::parse(json_text, nullptr, false);
    if (j.is_discarded()) return Status::success(); // tinygltf reports the syntax error
    auto names = [&](const char* key) {
        std::vector<std::string> v;
        const auto it = j.find(key);
        if (it != j.end() && it->is_array())
            for (const auto& e : *it)
                if (e.is_string()) v.push_back(e.get<std::string>());
        return v;
    };
    for (const std::string& e : names("extensionsRequired"))
        if (!extension_supported(e))
            return Status::error(path + ": /extensionsRequired: extension '" + e + "' is not supported");
    for (const std::string& e : names("extensionsUsed"))
        if (!extension_supported(e))
            out.warnings.push_back(path + ": /extensionsUsed: extension '" + e + "' is not supported; ignored");
    return Status::success();
}

glm::mat4 node_local_matrix(const tinygltf::Node& n) {
    if (n.matrix.size() == 16) {
        float m[16];
        for (int i = 0; i < 16; ++i) m[i] = static_cast<float>(n.matrix[i]);
        return glm::make_mat4(m); // glTF matrices are column-major, like glm
    }
    glm::mat4 t(1.0f);
    if (n.translation.size() == 3)
        t = glm::translate(t, glm::vec3(static_cast<float>(n.translation[0]), static_cast<float>(n.translation[1]),
                                        static_cast<float>(n.translation[2])));
    glm::mat4 r(1.0f);
    if (n.rotation.size() == 4) {
        const glm::quat q(static_cast<float>(n.rotation[3]), static_cast<float>(n.rotation[0]),
                          static_cast<float>(n.rotation[1]), static_cast<float>(n.rotation[2]));
        r = glm::mat4_cast(glm::normalize(q));
    }
    glm::mat4 s(1.0f);
    if (n.scale.size() == 3)
        s = glm::scale(s, glm::vec3(static_cast<float>(n.scale[0]), static_cast<float>(n.scale[1]),
                                    static_cast<float>(n.scale[2])));
    return t * r * s;
}

double ext_number(const tinygltf::ExtensionMap& exts, const char* ext, const char* key, double fallback) {
    const auto it = exts.find(ext);
    if (it == exts.end() || !it->second.IsObject() || !it->second.Has(key)) return fallback;
    const tinygltf::Value& v = it->second.Get(key);
    return v.IsNumber() || v.IsInt() ? v.GetNumberAsDouble() : fallback;
}

Status convert_material(const std::string& path, const tinygltf::Model& model, int index,
                        gltf::TextureImporter& textures, MaterialIR& ir, SceneIR& out) {
    const tinygltf::Material& m = model.materials[static_cast<size_t>(index)];
    const std::string where = path + ": /materials/" + std::to_string(index) + ": ";
    const std::vector<double>& bc = m.pbrMetallicRoughness.baseColorFactor;
    glm::vec3 base(1.0f);
    if (bc.size() >= 3) base = glm::vec3(static_cast<float>(bc[0]), static_cast<float>(bc[1]), static_cast<float>(bc[2]));
    ir.name = file_name_of(path) + "#" + (m.name.empty() ? std::to_string(index) : m.name);
    ir.material = make_material(format::MaterialType::Pbr, base);
    format::Material& f = ir.material;
    f.metallic = static_cast<float>(m.pbrMetallicRoughness.metallicFactor);
    f.roughness = static_cast<float>(m.pbrMetallicRoughness.roughnessFactor);
    const float strength = static_cast<float>(ext_number(m.extensions, "KHR_materials_emissive_strength",
                                                         "emissiveStrength", 1.0));
    for (int i = 0; i < 3; ++i)
        f.emission[i] = m.emissiveFactor.size() == 3 ? static_cast<float>(m.emissiveFactor[i]) * strength : 0.0f;
    f.ior = static_cast<float>(ext_number(m.extensions, "KHR_materials_ior", "ior", 1.5));
    f.transmission =
        static_cast<float>(ext_number(m.extensions, "KHR_materials_transmission", "transmissionFactor", 0.0));
    if (m.doubleSided) f.flags |= format::kMaterialDoubleSided;
    f.base_alpha = bc.size() >= 4 ? static_cast<float>(bc[3]) : 1.0f;
    if (m.alphaMode == "MASK") {
        f.alpha_mode = static_cast<uint32_t>(format::AlphaMode::Mask);
        f.alpha_cutoff = static_cast<float>(m.alphaCutoff);
    } else if (m.alphaMode == "BLEND") {
        f.alpha_mode = static_cast<uint32_t>(format::AlphaMode::Blend);
    } else if (!m.alphaMode.empty() && m.alphaMode != "OPAQUE") {
        return Status::error(where + "alphaMode '" + m.alphaMode + "' is not OPAQUE, MASK or BLEND");
    }
    if (!(f.base_alpha >= 0.0f && f.base_alpha <= 1.0f)) return Status::error(where + "baseColorFactor alpha must be in [0, 1]");
    if (!(f.alpha_cutoff >= 0.0f) || !std::isfinite(f.alpha_cutoff))
        return Status::error(where + "alphaCutoff must be finite and >= 0");
    for (int i = 0; i < 3; ++i)
        if (!(f.base_color[i] >= 0.0f && f.base_color[i] <= 1.0f))
            return Status::error(where + "baseColorFactor must be in [0, 1]");
    for (int i = 0; i < 3; ++i)
        if (!(f.emission[i] >= 0.0f) || !std::isfinite(f.emission[i]))
            return Status::error(where + "emission must be finite and non-negative");
    if (!(f.metallic >= 0.0f && f.metallic <= 1.0f)) return Status::error(where + "metallicFactor must be in [0, 1]");
    if (!(f.roughness >= 0.0f && f.roughness <= 1.0f))
        return Status::error(where + "roughnessFactor must be in [0, 1]");
    if (!(f.ior > 0.0f) || !std::isfinite(f.ior)) return Status::error(where + "KHR_materials_ior ior must be > 0");
    if (!(f.transmission >= 0.0f && f.transmission <= 1.0f))
        return Status::error(where + "transmissionFactor must be in [0, 1]");
    // KHR_materials_transmission: a dielectric tinted by the base colour, picked when transmission
    // dominates a non-metal (metals do not transmit; Kiln has no mixed lobe, so the decision is per
    // material). The metalness is metallicFactor times the texture's blue channel at its most
    // metallic texel: a factor left at glTF's default 1 over an all-dielectric texture
    // (TransmissionRoughnessTest) transmits, a texture with metal texels does not. Roughness
    // (factor x texture G) makes it the rough microfacet interface (runtime/core/bsdf_dielectric.h).
    if (f.transmission >= 0.5f) {
        float metalness = f.metallic;
        const auto& mr = m.pbrMetallicRoughness.metallicRoughnessTexture;
        if (metalness >= 0.5f && mr.index >= 0) {
            float most_metal = 1.0f;
            KILN_TRY(textures.max_texel(mr.index, 2, where + "pbrMetallicRoughness/metallicRoughnessTexture", most_metal));
            metalness *= most_metal;
        }
        if (metalness < 0.5f) f.type = static_cast<uint32_t>(format::MaterialType::Dielectric);
    }
    return textures.import_material(index, f, out);
}

/// TEXCOORD_1 into md.uvs1 for a primitive whose material reads it (Material::uv_sets); without the
/// attribute the second set reads (0, 0), with a warning.
Status read_uv1(const tinygltf::Model& model, const tinygltf::Primitive& prim, size_t vcount, const std::string& where,
                uint32_t uv_sets, std::vector<float>& floats, MeshData& md, SceneIR& out) {
    md.want_uv1 = true;
    md.tangent_uv_set = (uv_sets & format::kUvSet1Normal) != 0u ? 1u : 0u;
    const auto it = prim.attributes.find("TEXCOORD_1");
    if (it == prim.attributes.end()) {
        out.warnings.push_back(where + ": the material reads TEXCOORD_1 but the primitive has none; it reads (0, 0)");
        return Status::success();
    }
    KILN_TRY(gltf::read_accessor(model, it->second, 2, floats, where + "/attributes/TEXCOORD_1"));
    if (floats.size() != vcount * 2)
        return Status::error(where + "/attributes/TEXCOORD_1: count differs from POSITION");
    md.uvs1.resize(vcount);
    std::memcpy(md.uvs1.data(), floats.data(), vcount * sizeof(glm::vec2));
    return Status::success();
}

struct Instance {
    int node; ///< -1 when placed without the node hierarchy (GltfNodes::MeshesOnly)
    int mesh;
    glm::mat4 world;
    int gpu_instance = -1; ///< index in the node's EXT_mesh_gpu_instancing arrays, or -1
};

/// One EXT_mesh_gpu_instancing attribute (TRANSLATION, ROTATION, SCALE) of a node: `comps` floats
/// per instance into `values`, or nothing when the node does not give it.
Status gpu_instancing_attribute(const tinygltf::Model& model, const tinygltf::Value& attributes, const char* name,
                                int comps, const std::string& where, std::vector<float>& values) {
    values.clear();
    if (!attributes.Has(name)) return Status::success();
    const tinygltf::Value& v = attributes.Get(name);
    if (!v.IsInt() && !v.IsNumber()) return Status::error(where + "/" + name + ": expected an accessor index");
    return gltf::read_accessor(model, v.GetNumberAsInt(), comps, values, where + "/" + name);
}

/// The instance matrices (node space, T * R * S per instance) of a node's EXT_mesh_gpu_instancing,
/// or none when the node does not use it.
Status gpu_instance_matrices(const std::string& path, const tinygltf::Model& model, int node_index,
                             std::vector<glm::mat4>& out) {
    out.clear();
    const tinygltf::Node& node = model.nodes[static_cast<size_t>(node_index)];
    const auto ext = node.extensions.find("EXT_mesh_gpu_instancing");
    if (ext == node.extensions.end()) return Status::success();
    const std::string where = path + ": /nodes/" + std::to_string(node_index) + "/extensions/EXT_mesh_gpu_instancing/attributes";
    if (!ext->second.IsObject() || !ext->second.Has("attributes") || !ext->second.Get("attributes").IsObject())
        return Status::error(where + ": expected an object of accessors");
    const tinygltf::Value& attributes = ext->second.Get("attributes");
    std::vector<float> t, r, s;
    KILN_TRY(gpu_instancing_attribute(model, attributes, "TRANSLATION", 3, where, t));
    KILN_TRY(gpu_instancing_attribute(model, attributes, "ROTATION", 4, where, r));
    KILN_TRY(gpu_instancing_attribute(model, attributes, "SCALE", 3, where, s));
    const size_t count = !t.empty() ? t.size() / 3 : !r.empty() ? r.size() / 4 : s.size() / 3;
    if ((!t.empty() && t.size() != count * 3) || (!r.empty() && r.size() != count * 4) ||
        (!s.empty() && s.size() != count * 3))
        return Status::error(where + ": TRANSLATION, ROTATION and SCALE have different counts");
    out.reserve(count);
    for (size_t i = 0; i < count; ++i) {
        glm::mat4 m(1.0f);
        if (!t.empty()) m = glm::translate(m, glm::vec3(t[3 * i], t[3 * i + 1], t[3 * i + 2]));
        if (!r.empty()) {
            const glm::quat q(r[4 * i + 3], r[4 * i], r[4 * i + 1], r[4 * i + 2]);
            m = m * glm::mat4_cast(glm::normalize(q));
        }
        if (!s.empty()) m = glm::scale(m, glm::vec3(s[3 * i], s[3 * i + 1], s[3 * i + 2]));
        out.push_back(m);
    }
    return Status::success();
}

/// The triangle primitives of model.meshes[mesh_index] as parts of `parsed` (materials converted on
/// first use into `out`, as `material_map` and `default_material` record; geometry read once per
/// set of accessors through `geometry`).
Status read_mesh_parts(const std::string& path, const tinygltf::Model& model, int mesh_index,
                       uint32_t material_override, gltf::TextureImporter& textures, gltf::PrimitiveGeometry& geometry,
                       std::vector<uint32_t>& material_map, uint32_t& default_material,
                       uint32_t& skipped_primitives, MeshSourceIR& parsed, SceneIR& out) {
    const tinygltf::Mesh& mesh = model.meshes[static_cast<size_t>(mesh_index)];
    std::vector<float> floats;
    for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
        const tinygltf::Primitive& prim = mesh.primitives[pi];
        const std::string where =
            path + ": /meshes/" + std::to_string(mesh_index) + "/primitives/" + std::to_string(pi);
        const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP &&
            mode != TINYGLTF_MODE_TRIANGLE_FAN) {
            ++skipped_primitives;
            continue;
        }
        if (prim.attributes.find("POSITION") == prim.attributes.end())
            return Status::error(where + ": no POSITION attribute");
        std::shared_ptr<const MeshData> shape;
        KILN_TRY(geometry.read(prim, mode, where, shape));
        if (shape == nullptr) continue; // no vertices, no triangles

        uint32_t material = material_override;
        if (material == format::kNone) {
            if (prim.material >= 0) {
                if (static_cast<size_t>(prim.material) >= model.materials.size())
                    return Status::error(where + "/material: material does not exist");
                uint32_t& slot = material_map[static_cast<size_t>(prim.material)];
                if (slot == format::kNone) {
                    MaterialIR ir;
                    KILN_TRY(convert_material(path, model, prim.material, textures, ir, out));
                    out.materials.push_back(ir);
                    slot = static_cast<uint32_t>(out.materials.size() - 1);
                }
                material = slot;
            } else {
                if (default_material == format::kNone) {
                    // glTF 2.0 default material: baseColor 1, metallic 1, roughness 1.
                    MaterialIR ir;
                    ir.name = file_name_of(path) + "#default";
                    ir.material = make_material(format::MaterialType::Pbr, glm::vec3(1.0f));
                    ir.material.metallic = 1.0f;
                    ir.material.roughness = 1.0f;
                    out.materials.push_back(ir);
                    default_material = static_cast<uint32_t>(out.materials.size() - 1);
                }
                material = default_material;
            }
        }
        const format::Material& mat = out.materials[material].material;
        const bool want_tangents = mat.normal_texture != format::kNone;
        if (mat.uv_sets == 0u) {
            parsed.parts.push_back({geometry.with_tangents(shape, want_tangents), material});
            continue;
        }
        // The second uv set is this material's choice: its own copy of the geometry.
        auto md = std::make_shared<MeshData>(*shape);
        KILN_TRY(read_uv1(model, prim, md->positions.size(), where, mat.uv_sets, floats, *md, out));
        md->want_tangents = want_tangents;
        parsed.parts.push_back({std::move(md), material});
    }
    return Status::success();
}


} // namespace

Status import_gltf(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                   const std::string& object_name, SceneIR& out, GltfNodes nodes) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const bool binary = ext == ".glb";
    KILN_TRY(check_extensions(path, binary, out));

    tinygltf::TinyGLTF loader;
    gltf::ImageBytes image_bytes;
    loader.SetImageLoader(gltf::capture_image, &image_bytes);
    tinygltf::Model model;
    std::string err, warn;
    const bool ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                           : loader.LoadASCIIFromFile(&model, &err, &warn, path);
    auto lines = [](const std::string& text) {
        std::vector<std::string> v;
        std::istringstream in(text);
        std::string l;
        while (std::getline(in, l))
            if (!l.empty()) v.push_back(l);
        return v;
    };
    if (!ok) {
        std::string msg;
        for (const std::string& l : lines(err)) msg += (msg.empty() ? "" : "; ") + l;
        return Status::error(path + ": glTF load failed: " + (msg.empty() ? std::string("unknown error") : msg));
    }
    for (const std::string& l : lines(warn)) out.warnings.push_back(path + ": " + l);
    for (const std::string& l : lines(err)) out.warnings.push_back(path + ": " + l);

    // Instances: the default scene's nodes (scene 0 when unset), or every root node without scenes.
    std::vector<int> roots;
    if (!model.scenes.empty()) {
        const int s = model.defaultScene >= 0 && static_cast<size_t>(model.defaultScene) < model.scenes.size()
                          ? model.defaultScene
                          : 0;
        roots = model.scenes[static_cast<size_t>(s)].nodes;
    } else {
        std::vector<bool> is_child(model.nodes.size(), false);
        for (const tinygltf::Node& n : model.nodes)
            for (int c : n.children)
                if (c >= 0 && static_cast<size_t>(c) < model.nodes.size()) is_child[static_cast<size_t>(c)] = true;
        for (size_t i = 0; i < model.nodes.size(); ++i)
            if (!is_child[i]) roots.push_back(static_cast<int>(i));
    }
    std::vector<Instance> instances;
    std::vector<Instance> stack;
    std::vector<glm::mat4> gpu_matrices;
    if (nodes == GltfNodes::MeshesOnly) {
        // The CIS 565 seed's loader: every mesh once, in mesh order, node transforms ignored.
        for (size_t m = 0; m < model.meshes.size(); ++m) instances.push_back({-1, static_cast<int>(m), world_from_object});
        roots.clear();
    }
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, -1, world_from_object});
    size_t visits = 0;
    while (!stack.empty()) {
        const Instance cur = stack.back();
        stack.pop_back();
        if (cur.node < 0 || static_cast<size_t>(cur.node) >= model.nodes.size())
            return Status::error(path + ": node " + std::to_string(cur.node) + " does not exist");
        if (++visits > model.nodes.size() * 64 + 1024)
            return Status::error(path + ": node hierarchy has a cycle");
        const tinygltf::Node& n = model.nodes[static_cast<size_t>(cur.node)];
        const glm::mat4 world = cur.world * node_local_matrix(n);
        if (n.mesh >= 0) {
            if (static_cast<size_t>(n.mesh) >= model.meshes.size())
                return Status::error(path + ": /nodes/" + std::to_string(cur.node) + ": mesh does not exist");
            // EXT_mesh_gpu_instancing: the node's mesh at each instance transform, applied in
            // the node's space before the node's own transform.
            KILN_TRY(gpu_instance_matrices(path, model, cur.node, gpu_matrices));
            if (gpu_matrices.empty()) instances.push_back({cur.node, n.mesh, world});
            for (size_t g = 0; g < gpu_matrices.size(); ++g)
                instances.push_back({cur.node, n.mesh, world * gpu_matrices[g], static_cast<int>(g)});
        }
        for (auto c = n.children.rbegin(); c != n.children.rend(); ++c) stack.push_back({*c, -1, world});
    }
    // Exporters and hand-written files sometimes list meshes that no node (or no scene) places;
    // such a file has nothing else to show, so its meshes are imported the seed's way.
    if (instances.empty() && !model.meshes.empty()) {
        out.warnings.push_back(path + ": no node of the default scene places a mesh; each of its " +
                               std::to_string(model.meshes.size()) + " meshes imported once, without node transforms");
        for (size_t m = 0; m < model.meshes.size(); ++m) instances.push_back({-1, static_cast<int>(m), world_from_object});
    }

    // Reserve the output once: instances of small meshes would otherwise regrow it many times.
    // With instancing on nothing is flattened here (resolve_instancing reserves its own).
    if (!out.instancing) {
        size_t expected = 0;
        for (const Instance& inst : instances) {
            for (const tinygltf::Primitive& prim : model.meshes[static_cast<size_t>(inst.mesh)].primitives) {
                const auto pos = prim.attributes.find("POSITION");
                const int acc = prim.indices >= 0 ? prim.indices : pos != prim.attributes.end() ? pos->second : -1;
                if (acc >= 0 && static_cast<size_t>(acc) < model.accessors.size())
                    expected += model.accessors[static_cast<size_t>(acc)].count;
            }
        }
        expected = std::min<size_t>(expected, size_t{1} << 28); // a hint only; corners bound the triangles
        out.triangle_positions.reserve(out.triangle_positions.size() + expected / 3 + 1);
        out.triangle_attributes.reserve(out.triangle_attributes.size() + expected / 3 + 1);
    }

    gltf::TextureImporter textures(path, model, image_bytes, out.cache);
    gltf::PrimitiveGeometry geometry(model);
    std::vector<uint32_t> material_map(model.materials.size(), format::kNone);
    uint32_t default_material = format::kNone;
    uint32_t skipped_primitives = 0;

    for (const Instance& inst : instances) {
        const tinygltf::Mesh& mesh = model.meshes[static_cast<size_t>(inst.mesh)];
        const std::string node_name = inst.node >= 0 ? model.nodes[static_cast<size_t>(inst.node)].name : "";
        ObjectIR obj;
        obj.kind = format::ObjectKind::Mesh;
        const std::string part = !node_name.empty() ? node_name
                                 : !mesh.name.empty() ? mesh.name
                                 : inst.node >= 0 ? "node" + std::to_string(inst.node)
                                                  : "mesh" + std::to_string(inst.mesh);
        const std::string gpu = inst.gpu_instance >= 0 ? "[" + std::to_string(inst.gpu_instance) + "]" : "";
        obj.name = mesh_object_name(path, object_name, part + gpu, instances.size() == 1);
        obj.source_file = path;
        obj.material = material_override;

        // Each glTF mesh is read once per import: the nodes placing it again reuse its parts.
        const std::string key = "gltf:" + path + "|" + std::to_string(material_override) + "|" + std::to_string(inst.mesh);
        uint32_t source = find_mesh_source(out, key);
        if (source == format::kNone) {
            MeshSourceIR parsed;
            parsed.key = key;
            parsed.name = path + "#" + (mesh.name.empty() ? "mesh" + std::to_string(inst.mesh) : mesh.name);
            KILN_TRY(read_mesh_parts(path, model, inst.mesh, material_override, textures, geometry, material_map,
                                     default_material, skipped_primitives, parsed, out));
            source = add_mesh_source(out, std::move(parsed));
        }
        size_t triangles = 0;
        for (const MeshPartIR& p : out.mesh_sources[source].parts) triangles += p.data->indices.size() / 3;
        if (triangles == 0) continue; // points and lines only, or empty primitives: nothing to place
        const PlaceResult placed = place_mesh_source(out, source, inst.world, static_cast<uint32_t>(out.objects.size()));
        obj.triangle_count = placed.appended.triangles;
        obj.dropped_triangles = placed.appended.dropped;
        out.objects.push_back(obj);
    }
    if (skipped_primitives > 0)
        out.warnings.push_back(path + ": skipped " + std::to_string(skipped_primitives) +
                               " point/line primitives (only triangle modes are rendered)");
    if (instances.empty()) out.warnings.push_back(path + ": the glTF scene has no mesh nodes");
    return Status::success();
}


} // namespace kiln::compiler
