#pragma once
/// \file
/// Recognises a file by its first bytes, so a tool handed the wrong kind of file (a .kiln given to
/// the compiler, a scene JSON or an image given to kiln-dump) can say what it got instead of
/// reporting a syntax error at 1:1 or a bad magic.

#include <cstdint>
#include <span>
#include <string>

namespace kiln::format {

/// What a file's content is, by its magic number or first text.
enum class FileKind {
    Unknown,
    Kiln, ///< a compiled .kiln file (kMagic)
    Json, ///< JSON text: a scene, or a .gltf model
    Glb,  ///< a binary glTF model
    Obj,  ///< a Wavefront OBJ mesh
    Ply,  ///< a PLY mesh
    Png,
    Jpeg,
    RadianceHdr,
    OpenExr,
};

/// How many leading bytes detect_file_kind looks at (at most).
inline constexpr size_t kFileKindProbeBytes = 512;

/// The kind of content `head` (the first bytes of a file) starts.
FileKind detect_file_kind(std::span<const uint8_t> head);

/// Reads the first bytes of `path` and detects them; Unknown when the file cannot be read or is
/// not a regular file (a pipe is never read from).
FileKind detect_file_kind(const std::string& path);

/// "a compiled .kiln file", "a PNG image", ...; "" for Unknown.
const char* file_kind_description(FileKind kind);

/// True for the kinds that are meshes kiln-compile imports through a scene (glTF, OBJ, PLY).
bool is_mesh_kind(FileKind kind);

} // namespace kiln::format
