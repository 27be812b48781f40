/// \file
/// Wavefront OBJ import through tinyobjloader: triangulated faces, normals and UVs when present,
/// one Diffuse material per .mtl material used (Kd base colour, Ke emission).

#include "compiler/mesh_builder.h"
#include "compiler/mesh_import.h"

#include <tiny_obj_loader.h>

#include <cmath>
#include <filesystem>
#include <sstream>

namespace kiln::compiler {

namespace {

void add_tool_warnings(const std::string& path, const std::string& text, SceneIR& out) {
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line))
        if (!line.empty()) out.warnings.push_back(path + ": " + line);
}

bool valid_color(const float c[3]) {
    for (int i = 0; i < 3; ++i)
        if (!std::isfinite(c[i]) || c[i] < 0.0f) return false;
    return true;
}

} // namespace

Status import_obj(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                  const std::string& object_name, SceneIR& out) {
    tinyobj::ObjReaderConfig config;
    config.triangulate = true;
    config.vertex_color = false;
    config.mtl_search_path = std::filesystem::path(path).parent_path().string();
    tinyobj::ObjReader reader;
    if (!reader.ParseFromFile(path, config)) {
        std::string err = reader.Error();
        while (!err.empty() && err.back() == '\n') err.pop_back();
        return Status::error(path + ": OBJ parse failed: " + (err.empty() ? std::string("unknown error") : err));
    }
    add_tool_warnings(path, reader.Warning(), out);

    const tinyobj::attrib_t& attrib = reader.GetAttrib();
    const std::vector<tinyobj::shape_t>& shapes = reader.GetShapes();
    const std::vector<tinyobj::material_t>& materials = reader.GetMaterials();

    MeshData md;
    const size_t vcount = attrib.vertices.size() / 3;
    const size_t ncount = attrib.normals.size() / 3;
    const size_t tcount = attrib.texcoords.size() / 2;
    md.positions.resize(vcount);
    for (size_t i = 0; i < vcount; ++i)
        md.positions[i] = glm::vec3(attrib.vertices[3 * i], attrib.vertices[3 * i + 1], attrib.vertices[3 * i + 2]);
    md.normals.resize(ncount);
    for (size_t i = 0; i < ncount; ++i)
        md.normals[i] = glm::vec3(attrib.normals[3 * i], attrib.normals[3 * i + 1], attrib.normals[3 * i + 2]);
    md.uvs.resize(tcount);
    for (size_t i = 0; i < tcount; ++i)
        md.uvs[i] = glm::vec2(attrib.texcoords[2 * i], 1.0f - attrib.texcoords[2 * i + 1]);

    size_t corners = 0;
    for (const tinyobj::shape_t& s : shapes) corners += s.mesh.indices.size();
    md.indices.reserve(corners);
    if (ncount) md.normal_indices.reserve(corners);
    if (tcount) md.uv_indices.reserve(corners);
    md.materials.reserve(corners / 3);

    // OBJ material id -> scene material index, created on first use.
    std::vector<uint32_t> material_map(materials.size(), format::kNone);
    uint32_t fallback = material_override;
    const std::string file = file_name_of(path);

    for (const tinyobj::shape_t& s : shapes) {
        const std::vector<tinyobj::index_t>& idx = s.mesh.indices;
        size_t base = 0;
        for (size_t f = 0; f < s.mesh.num_face_vertices.size(); ++f) {
            const size_t n = s.mesh.num_face_vertices[f];
            if (n != 3) { // triangulate=true guarantees triangles; anything else is skipped
                base += n;
                continue;
            }
            for (size_t k = 0; k < 3; ++k) {
                const tinyobj::index_t& c = idx[base + k];
                if (c.vertex_index < 0 || static_cast<size_t>(c.vertex_index) >= vcount)
                    return Status::error(path + ": shape '" + s.name + "' face " + std::to_string(f) +
                                         ": vertex index " + std::to_string(c.vertex_index) + " out of range (" +
                                         std::to_string(vcount) + " vertices)");
                if (c.normal_index >= 0 && static_cast<size_t>(c.normal_index) >= ncount)
                    return Status::error(path + ": shape '" + s.name + "' face " + std::to_string(f) +
                                         ": normal index out of range");
                if (c.texcoord_index >= 0 && static_cast<size_t>(c.texcoord_index) >= tcount)
                    return Status::error(path + ": shape '" + s.name + "' face " + std::to_string(f) +
                                         ": texcoord index out of range");
                md.indices.push_back(static_cast<uint32_t>(c.vertex_index));
                if (ncount)
                    md.normal_indices.push_back(c.normal_index >= 0 ? static_cast<uint32_t>(c.normal_index)
                                                                    : format::kNone);
                if (tcount)
                    md.uv_indices.push_back(c.texcoord_index >= 0 ? static_cast<uint32_t>(c.texcoord_index)
                                                                  : format::kNone);
            }
            base += 3;

            uint32_t mat = material_override;
            if (mat == format::kNone) {
                const int id = f < s.mesh.material_ids.size() ? s.mesh.material_ids[f] : -1;
                if (id >= 0 && static_cast<size_t>(id) < materials.size()) {
                    if (material_map[id] == format::kNone) {
                        const tinyobj::material_t& m = materials[id];
                        if (!valid_color(m.diffuse) || !valid_color(m.emission))
                            return Status::error(path + ": material '" + m.name +
                                                 "': Kd and Ke must be finite and non-negative");
                        MaterialIR ir;
                        ir.name = file + "#" + m.name;
                        ir.material = make_material(format::MaterialType::Diffuse,
                                                    glm::vec3(m.diffuse[0], m.diffuse[1], m.diffuse[2]));
                        for (int i = 0; i < 3; ++i) ir.material.emission[i] = m.emission[i];
                        out.materials.push_back(ir);
                        material_map[id] = static_cast<uint32_t>(out.materials.size() - 1);
                    }
                    mat = material_map[id];
                } else {
                    if (fallback == format::kNone) fallback = default_diffuse_material(out);
                    mat = fallback;
                }
            }
            md.materials.push_back(mat);
        }
    }

    const std::string part = shapes.size() == 1 && !shapes[0].name.empty() ? shapes[0].name : std::string("mesh");
    place_file_mesh(add_file_mesh_source(path, material_override, part, material_override, std::move(md), out),
                    world_from_object, path, object_name, "OBJ", out);
    return Status::success();
}

} // namespace kiln::compiler
