#include "runtime/host/file_kind.h"

namespace kiln::host {
namespace {

constexpr const char* kScene =
    ", not a compiled .kiln file; compile a scene first: kiln-compile SCENE.json -o SCENE.kiln, "
    "then "
    "kiln-render SCENE.kiln (a .gltf model is named by a scene's GLTF entry; docs/scene-format.md)";
constexpr const char* kMesh =
    "; kiln-render takes compiled .kiln files: name the model in a scene JSON (an Objects entry "
    "with "
    "TYPE mesh, or a GLTF entry; docs/scene-format.md) and compile that with kiln-compile";
constexpr const char* kImage =
    "; kiln-render takes compiled .kiln files (an environment map goes into one with "
    "kiln-compile SCENE.json --env MAP)";

} // namespace

std::string explain_non_kiln(format::FileKind kind) {
    using format::FileKind;
    const std::string what = format::file_kind_description(kind);
    switch (kind) {
    case FileKind::Kiln:
    case FileKind::Unknown:
        return {};
    case FileKind::Json:
        return what + kScene;
    case FileKind::Glb:
    case FileKind::Obj:
    case FileKind::Ply:
        return what + kMesh;
    case FileKind::Png:
    case FileKind::Jpeg:
    case FileKind::RadianceHdr:
    case FileKind::OpenExr:
        return what + kImage;
    }
    return {};
}

std::string describe_non_kiln_file(const std::string& path) {
    return explain_non_kiln(format::detect_file_kind(path));
}

} // namespace kiln::host
