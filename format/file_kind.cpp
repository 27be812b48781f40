#include "format/file_kind.h"

#include "format/kiln_format.h"

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string_view>

namespace kiln::format {

namespace {

bool starts_with(std::span<const uint8_t> head, std::string_view magic) {
    return head.size() >= magic.size() && std::memcmp(head.data(), magic.data(), magic.size()) == 0;
}

bool is_blank(uint8_t c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

/// The first non-blank byte after an optional UTF-8 byte-order mark.
size_t first_text_byte(std::span<const uint8_t> head) {
    size_t i = starts_with(head, "\xEF\xBB\xBF") ? 3 : 0;
    while (i < head.size() && is_blank(head[i]))
        ++i;
    return i;
}

/// An OBJ file: its first line that is not blank or a '#' comment starts with an OBJ keyword.
bool looks_like_obj(std::span<const uint8_t> head) {
    size_t i = first_text_byte(head);
    while (i < head.size() && head[i] == '#') { // skip comment lines
        while (i < head.size() && head[i] != '\n')
            ++i;
        while (i < head.size() && is_blank(head[i]))
            ++i;
    }
    size_t end = i;
    while (end < head.size() && !is_blank(head[end]))
        ++end;
    if (end == head.size() || end == i)
        return false;
    const std::string_view word(reinterpret_cast<const char*>(head.data()) + i, end - i);
    static constexpr std::array<std::string_view, 10> kKeywords = {
        "v", "vt", "vn", "vp", "f", "o", "g", "s", "mtllib", "usemtl"};
    for (const std::string_view k : kKeywords) {
        if (word == k)
            return true;
    }
    return false;
}

} // namespace

FileKind detect_file_kind(std::span<const uint8_t> head) {
    if (head.size() >= sizeof(kMagic) && std::memcmp(head.data(), kMagic, sizeof(kMagic)) == 0)
        return FileKind::Kiln;
    if (starts_with(head, "glTF"))
        return FileKind::Glb;
    if (starts_with(head, "\x89PNG\r\n\x1a\n"))
        return FileKind::Png;
    if (starts_with(head, "\xFF\xD8\xFF"))
        return FileKind::Jpeg;
    if (starts_with(head, "#?RADIANCE") || starts_with(head, "#?RGBE"))
        return FileKind::RadianceHdr;
    if (starts_with(head, "\x76\x2F\x31\x01"))
        return FileKind::OpenExr;
    if (starts_with(head, "ply\n") || starts_with(head, "ply\r\n"))
        return FileKind::Ply;
    const size_t text = first_text_byte(head);
    if (text < head.size() && (head[text] == '{' || head[text] == '['))
        return FileKind::Json;
    if (looks_like_obj(head))
        return FileKind::Obj;
    return FileKind::Unknown;
}

FileKind detect_file_kind(const std::string& path) {
    std::error_code ec; // a pipe is not read: the bytes taken would be lost to the real reader
    if (!std::filesystem::is_regular_file(path, ec))
        return FileKind::Unknown;
    std::ifstream in(path, std::ios::binary);
    std::array<uint8_t, kFileKindProbeBytes> head{};
    in.read(reinterpret_cast<char*>(head.data()), head.size());
    const auto n = static_cast<size_t>(in.gcount());
    return detect_file_kind(std::span<const uint8_t>(head.data(), n));
}

const char* file_kind_description(FileKind kind) {
    switch (kind) {
    case FileKind::Kiln:
        return "a compiled .kiln file";
    case FileKind::Json:
        return "JSON text (a scene or a .gltf model)";
    case FileKind::Glb:
        return "a binary glTF (.glb) model";
    case FileKind::Obj:
        return "a Wavefront OBJ mesh";
    case FileKind::Ply:
        return "a PLY mesh";
    case FileKind::Png:
        return "a PNG image";
    case FileKind::Jpeg:
        return "a JPEG image";
    case FileKind::RadianceHdr:
        return "a Radiance HDR image";
    case FileKind::OpenExr:
        return "an OpenEXR image";
    case FileKind::Unknown:
        break;
    }
    return "";
}

bool is_mesh_kind(FileKind kind) {
    return kind == FileKind::Glb || kind == FileKind::Obj || kind == FileKind::Ply;
}

} // namespace kiln::format
