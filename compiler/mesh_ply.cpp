/// \file
/// A small PLY reader (G. Turk's Polygon File Format): ascii, binary_little_endian and
/// binary_big_endian; `element vertex` (x y z, optional nx ny nz and u v / s t), `element face`
/// (vertex_indices / vertex_index lists, fan-triangulated) and `element tristrips` (vertex_indices,
/// -1 restarts a strip, alternate triangles flip winding). Every other element and property is skipped.

#include "compiler/compile_cache_products.h"
#include "compiler/mesh_builder.h"
#include "compiler/mesh_import.h"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace kiln::compiler {

namespace {

enum class PlyType { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64, Invalid };

PlyType parse_type(const std::string& s) {
    if (s == "char" || s == "int8") return PlyType::Int8;
    if (s == "uchar" || s == "uint8") return PlyType::UInt8;
    if (s == "short" || s == "int16") return PlyType::Int16;
    if (s == "ushort" || s == "uint16") return PlyType::UInt16;
    if (s == "int" || s == "int32") return PlyType::Int32;
    if (s == "uint" || s == "uint32") return PlyType::UInt32;
    if (s == "float" || s == "float32") return PlyType::Float32;
    if (s == "double" || s == "float64") return PlyType::Float64;
    return PlyType::Invalid;
}

size_t type_size(PlyType t) {
    switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8: return 1;
    case PlyType::Int16:
    case PlyType::UInt16: return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32: return 4;
    case PlyType::Float64: return 8;
    case PlyType::Invalid: break;
    }
    return 0;
}

/// What a property feeds.
enum class Role { Skip, X, Y, Z, NX, NY, NZ, U, V, Indices };

struct PlyProperty {
    std::string name;
    PlyType type = PlyType::Invalid;
    bool is_list = false;
    PlyType count_type = PlyType::Invalid;
    Role role = Role::Skip;
};

enum class ElementKind { Other, Vertex, Face, Tristrips };

struct PlyElement {
    std::string name;
    uint64_t count = 0;
    ElementKind kind = ElementKind::Other;
    std::vector<PlyProperty> properties;
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

/// Whitespace-separated numbers with line tracking.
class AsciiSource {
  public:
    AsciiSource(const std::string& data, size_t pos, int line) : data_(data), pos_(pos), line_(line) {}
    bool next(PlyType, double& v) {
        const size_t n = data_.size();
        while (pos_ < n) {
            const char c = data_[pos_];
            if (c == '\n') {
                ++line_;
            } else if (c != ' ' && c != '\t' && c != '\r') {
                break;
            }
            ++pos_;
        }
        if (pos_ >= n) return false;
        const char* first = data_.data() + pos_;
        const char* last = data_.data() + n;
        if (*first == '+') ++first; // from_chars does not take a leading '+'
        const auto [ptr, ec] = std::from_chars(first, last, v);
        if (ec != std::errc() || (ptr < last && !std::isspace(static_cast<unsigned char>(*ptr)))) return false;
        pos_ = static_cast<size_t>(ptr - data_.data());
        return true;
    }
    /// Bytes not read yet.
    size_t remaining() const { return data_.size() - pos_; }
    /// The fewest bytes one value takes (a digit; separators not counted).
    static size_t min_bytes(PlyType) { return 1; }
    std::string where() const {
        std::string s(1, ':');
        s += std::to_string(line_);
        return s;
    }

  private:
    const std::string& data_;
    size_t pos_;
    int line_;
};

/// Typed binary values of either byte order.
class BinarySource {
  public:
    BinarySource(const std::string& data, size_t pos, bool big) : data_(data), pos_(pos), big_(big) {}
    bool next(PlyType t, double& v) {
        const size_t sz = type_size(t);
        if (pos_ + sz > data_.size()) return false;
        unsigned char b[8];
        std::memcpy(b, data_.data() + pos_, sz);
        if (big_)
            for (size_t i = 0; i < sz / 2; ++i) std::swap(b[i], b[sz - 1 - i]);
        pos_ += sz;
        switch (t) {
        case PlyType::Int8: v = static_cast<int8_t>(b[0]); break;
        case PlyType::UInt8: v = b[0]; break;
        case PlyType::Int16: { int16_t x; std::memcpy(&x, b, 2); v = x; break; }
        case PlyType::UInt16: { uint16_t x; std::memcpy(&x, b, 2); v = x; break; }
        case PlyType::Int32: { int32_t x; std::memcpy(&x, b, 4); v = x; break; }
        case PlyType::UInt32: { uint32_t x; std::memcpy(&x, b, 4); v = x; break; }
        case PlyType::Float32: { float x; std::memcpy(&x, b, 4); v = static_cast<double>(x); break; }
        case PlyType::Float64: std::memcpy(&v, b, 8); break;
        case PlyType::Invalid: return false;
        }
        return true;
    }
    size_t remaining() const { return data_.size() - pos_; }
    static size_t min_bytes(PlyType t) { return type_size(t); }
    std::string where() const { return " (byte offset " + std::to_string(pos_) + ")"; }

  private:
    const std::string& data_;
    size_t pos_;
    bool big_;
};

struct PlyMesh {
    std::vector<glm::vec3> positions;
    std::vector<glm::vec3> normals;
    std::vector<glm::vec2> uvs;
    std::vector<int64_t> face_indices; ///< polygon corners, polygons separated by -1
    std::vector<int64_t> strip_indices; ///< strip vertices, strips separated by -1
    bool has_normals = false;
    bool has_uvs = false;
};

Role vertex_role(const std::string& n) {
    if (n == "x") return Role::X;
    if (n == "y") return Role::Y;
    if (n == "z") return Role::Z;
    if (n == "nx") return Role::NX;
    if (n == "ny") return Role::NY;
    if (n == "nz") return Role::NZ;
    if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s") return Role::U;
    if (n == "v" || n == "t" || n == "texture_v" || n == "texture_t") return Role::V;
    return Role::Skip;
}

template <class Source>
Status read_body(const std::string& path, Source& src, const std::vector<PlyElement>& elements, PlyMesh& mesh) {
    for (const PlyElement& el : elements) {
        // Each entry takes at least this many bytes (a list at least its count): a header may not
        // declare more entries than the rest of the file can hold, so that its counts cannot make
        // the importer allocate far more than the file (fuzz finding 10).
        size_t entry_bytes = 0;
        for (const PlyProperty& p : el.properties) entry_bytes += Source::min_bytes(p.is_list ? p.count_type : p.type);
        if (entry_bytes != 0 && el.count > src.remaining() / entry_bytes)
            return Status::error(path + src.where() + ": element '" + el.name + "' declares " +
                                 std::to_string(el.count) + " entries, more than the " +
                                 std::to_string(src.remaining()) + " bytes left in the file can hold");
        if (el.kind == ElementKind::Vertex) {
            mesh.positions.resize(el.count);
            if (mesh.has_normals) mesh.normals.resize(el.count);
            if (mesh.has_uvs) mesh.uvs.resize(el.count);
        }
        std::vector<int64_t>* list_out = el.kind == ElementKind::Face        ? &mesh.face_indices
                                         : el.kind == ElementKind::Tristrips ? &mesh.strip_indices
                                                                             : nullptr;
        if (el.properties.empty()) continue; // nothing stored, however many entries it declares
        for (uint64_t i = 0; i < el.count; ++i) {
            for (const PlyProperty& p : el.properties) {
                auto fail = [&](const char* what) {
                    return Status::error(path + src.where() + ": " + what + " for property '" + p.name +
                                         "' of element '" + el.name + "' " + std::to_string(i) + " of " +
                                         std::to_string(el.count));
                };
                double v = 0.0;
                if (p.is_list) {
                    if (!src.next(p.count_type, v)) return fail("truncated or malformed list count");
                    if (!(v >= 0.0) || v > 1.0e9 || v != std::floor(v)) return fail("invalid list count");
                    const uint64_t n = static_cast<uint64_t>(v);
                    for (uint64_t k = 0; k < n; ++k) {
                        if (!src.next(p.type, v)) return fail("truncated or malformed list item");
                        if (p.role == Role::Indices) {
                            const double lowest = el.kind == ElementKind::Tristrips ? -1.0 : 0.0;
                            if (v != std::floor(v) || v < lowest || v > 4294967295.0)
                                return fail("invalid vertex index");
                            list_out->push_back(static_cast<int64_t>(v));
                        }
                    }
                    if (p.role == Role::Indices && el.kind == ElementKind::Face) list_out->push_back(-1);
                    if (p.role == Role::Indices && el.kind == ElementKind::Tristrips) list_out->push_back(-1);
                    continue;
                }
                if (!src.next(p.type, v)) return fail("truncated or malformed value");
                if (el.kind != ElementKind::Vertex) continue;
                const float f = static_cast<float>(v);
                switch (p.role) {
                case Role::X: mesh.positions[i].x = f; break;
                case Role::Y: mesh.positions[i].y = f; break;
                case Role::Z: mesh.positions[i].z = f; break;
                // A lone nx (or u) without the rest of its set is ignored: the arrays exist only
                // for complete sets (fuzz finding tests/fuzz/regressions/ply/partial_normals.ply).
                case Role::NX: if (mesh.has_normals) mesh.normals[i].x = f; break;
                case Role::NY: if (mesh.has_normals) mesh.normals[i].y = f; break;
                case Role::NZ: if (mesh.has_normals) mesh.normals[i].z = f; break;
                case Role::U: if (mesh.has_uvs) mesh.uvs[i].x = f; break;
                case Role::V: if (mesh.has_uvs) mesh.uvs[i].y = 1.0f - f; break;
                case Role::Skip:
                case Role::Indices: break;
                }
            }
        }
    }
    return Status::success();
}

/// Parses the header; `body` is set to the first byte after end_header's line.
Status read_header(const std::string& path, const std::string& data, PlyFormat& format,
                   std::vector<PlyElement>& elements, size_t& body, int& body_line) {
    size_t pos = 0;
    int line_no = 0;
    bool have_format = false;
    while (true) {
        if (pos >= data.size()) return Status::error(path + ": PLY header has no end_header line");
        size_t eol = data.find('\n', pos);
        if (eol == std::string::npos) eol = data.size();
        std::string line = data.substr(pos, eol - pos);
        pos = eol + 1;
        ++line_no;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        const std::string where = path + ":" + std::to_string(line_no) + ": ";
        std::istringstream in(line);
        std::string word;
        in >> word;
        if (line_no == 1) {
            if (word != "ply") return Status::error(where + "not a PLY file (first line must be 'ply')");
            continue;
        }
        if (word.empty() || word == "comment" || word == "obj_info") continue;
        if (word == "format") {
            std::string fmt, version;
            in >> fmt >> version;
            if (fmt == "ascii") format = PlyFormat::Ascii;
            else if (fmt == "binary_little_endian") format = PlyFormat::BinaryLittle;
            else if (fmt == "binary_big_endian") format = PlyFormat::BinaryBig;
            else return Status::error(where + "unknown PLY format '" + fmt + "'");
            have_format = true;
        } else if (word == "element") {
            PlyElement el;
            std::string count;
            in >> el.name >> count;
            const auto [p, ec] = std::from_chars(count.data(), count.data() + count.size(), el.count);
            if (el.name.empty() || ec != std::errc() || p != count.data() + count.size())
                return Status::error(where + "expected 'element <name> <count>'");
            if (el.name == "vertex") el.kind = ElementKind::Vertex;
            else if (el.name == "face") el.kind = ElementKind::Face;
            else if (el.name == "tristrips") el.kind = ElementKind::Tristrips;
            for (const PlyElement& other : elements)
                if (other.kind != ElementKind::Other && other.kind == el.kind)
                    return Status::error(where + "duplicate element '" + el.name + "'");
            elements.push_back(el);
        } else if (word == "property") {
            if (elements.empty()) return Status::error(where + "property before any element");
            PlyProperty prop;
            std::string t;
            in >> t;
            if (t == "list") {
                std::string ct, it;
                in >> ct >> it >> prop.name;
                prop.is_list = true;
                prop.count_type = parse_type(ct);
                prop.type = parse_type(it);
                if (prop.count_type == PlyType::Invalid || prop.type == PlyType::Invalid || prop.name.empty())
                    return Status::error(where + "expected 'property list <count type> <item type> <name>'");
            } else {
                in >> prop.name;
                prop.type = parse_type(t);
                if (prop.type == PlyType::Invalid || prop.name.empty())
                    return Status::error(where + "expected 'property <type> <name>' with a PLY type");
            }
            PlyElement& el = elements.back();
            if (el.kind == ElementKind::Vertex && !prop.is_list) prop.role = vertex_role(prop.name);
            if ((el.kind == ElementKind::Face &&
                 (prop.name == "vertex_indices" || prop.name == "vertex_index")) ||
                (el.kind == ElementKind::Tristrips && prop.name == "vertex_indices")) {
                if (!prop.is_list) return Status::error(where + "'" + prop.name + "' must be a list property");
                prop.role = Role::Indices;
            }
            el.properties.push_back(prop);
        } else if (word == "end_header") {
            if (!have_format) return Status::error(where + "end_header before a format line");
            body = pos > data.size() ? data.size() : pos;
            body_line = line_no + 1;
            return Status::success();
        } else {
            return Status::error(where + "unknown PLY header keyword '" + word + "'");
        }
    }
}

bool has_role(const PlyElement& el, Role r) {
    for (const PlyProperty& p : el.properties)
        if (p.role == r) return true;
    return false;
}

} // namespace

Status parse_ply(const std::string& path, MeshData& md, uint32_t& small_polygons) {
    std::ifstream file(path, std::ios::binary);
    if (!file) return Status::error(path + ": cannot open PLY file");
    std::string data((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());

    PlyFormat format = PlyFormat::Ascii;
    std::vector<PlyElement> elements;
    size_t body = 0;
    int body_line = 0;
    KILN_TRY(read_header(path, data, format, elements, body, body_line));

    const PlyElement* vertex = nullptr;
    bool have_faces = false;
    for (const PlyElement& el : elements) {
        if (el.kind == ElementKind::Vertex) vertex = &el;
        if ((el.kind == ElementKind::Face || el.kind == ElementKind::Tristrips) && has_role(el, Role::Indices))
            have_faces = true;
    }
    if (!vertex || !has_role(*vertex, Role::X) || !has_role(*vertex, Role::Y) || !has_role(*vertex, Role::Z))
        return Status::error(path + ": PLY file has no 'element vertex' with x, y and z properties");
    if (!have_faces)
        return Status::error(path + ": PLY file has no 'element face' (vertex_indices) or 'element tristrips'");

    PlyMesh mesh;
    mesh.has_normals = has_role(*vertex, Role::NX) && has_role(*vertex, Role::NY) && has_role(*vertex, Role::NZ);
    mesh.has_uvs = has_role(*vertex, Role::U) && has_role(*vertex, Role::V);
    if (format == PlyFormat::Ascii) {
        AsciiSource src(data, body, body_line);
        KILN_TRY(read_body(path, src, elements, mesh));
    } else {
        BinarySource src(data, body, format == PlyFormat::BinaryBig);
        KILN_TRY(read_body(path, src, elements, mesh));
    }
    if (!mesh.has_normals) mesh.normals.clear();
    if (!mesh.has_uvs) mesh.uvs.clear();

    md = MeshData{};
    md.positions = std::move(mesh.positions);
    md.normals = std::move(mesh.normals);
    md.uvs = std::move(mesh.uvs);
    const int64_t vcount = static_cast<int64_t>(md.positions.size());
    md.indices.reserve(mesh.face_indices.size() + mesh.strip_indices.size() * 3);

    small_polygons = 0;
    // Faces: fan-triangulate each polygon (corners up to the -1 separator).
    for (size_t begin = 0; begin < mesh.face_indices.size();) {
        size_t end = begin;
        while (mesh.face_indices[end] != -1) ++end;
        for (size_t k = begin; k < end; ++k)
            if (mesh.face_indices[k] < 0 || mesh.face_indices[k] >= vcount)
                return Status::error(path + ": face vertex index " + std::to_string(mesh.face_indices[k]) +
                                     " out of range (" + std::to_string(vcount) + " vertices)");
        if (end - begin < 3) ++small_polygons;
        for (size_t k = begin + 2; k < end; ++k) {
            md.indices.push_back(static_cast<uint32_t>(mesh.face_indices[begin]));
            md.indices.push_back(static_cast<uint32_t>(mesh.face_indices[k - 1]));
            md.indices.push_back(static_cast<uint32_t>(mesh.face_indices[k]));
        }
        begin = end + 1;
    }
    // Strips: -1 restarts; odd triangles swap their first two corners to keep one winding.
    // Triangles with a repeated index are the strip's stitching, not geometry: skipped, not counted.
    int64_t strip_pos = 0;
    for (size_t k = 0; k < mesh.strip_indices.size(); ++k) {
        const int64_t idx = mesh.strip_indices[k];
        if (idx == -1) {
            strip_pos = 0;
            continue;
        }
        if (idx >= vcount)
            return Status::error(path + ": tristrip vertex index " + std::to_string(idx) + " out of range (" +
                                 std::to_string(vcount) + " vertices)");
        if (++strip_pos < 3) continue;
        int64_t a = mesh.strip_indices[k - 2], b = mesh.strip_indices[k - 1];
        const int64_t c = idx;
        if (a == b || b == c || a == c) continue;
        if ((strip_pos - 3) % 2 == 1) std::swap(a, b);
        md.indices.push_back(static_cast<uint32_t>(a));
        md.indices.push_back(static_cast<uint32_t>(b));
        md.indices.push_back(static_cast<uint32_t>(c));
    }
    return Status::success();
}

Status import_ply(const std::string& path, const glm::mat4& world_from_object, uint32_t material_override,
                  const std::string& object_name, SceneIR& out) {
    MeshData md;
    uint32_t small_polygons = 0;
    KILN_TRY(cached_parse_ply(out.cache, path, md, small_polygons));
    if (small_polygons > 0)
        out.warnings.push_back(path + ": skipped " + std::to_string(small_polygons) +
                               " faces with fewer than 3 vertices");

    const uint32_t material = material_override != format::kNone ? material_override : default_diffuse_material(out);
    place_file_mesh(add_file_mesh_source(path, material_override, "mesh", material, std::move(md), out),
                    world_from_object, path, object_name, "PLY", out);
    return Status::success();
}

} // namespace kiln::compiler
