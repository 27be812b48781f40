/// \file
/// kiln-compile's image decoders: the OpenImageIO plugin (image_plugin_abi.h), loaded once, on the
/// first image that must really be decoded. A missing or broken plugin is an error of that image,
/// never a crash; geometry-only scenes and images the compile cache holds never load it.

#include "compiler/compile_cache.h"
#include "compiler/image_plugin_abi.h"
#include "format/checksum.h"

#include <dlfcn.h>
#include <sys/stat.h>

#include <climits>
#include <cstdlib>
#include <filesystem>

#ifndef KILN_OIIO_LIBRARY
#define KILN_OIIO_LIBRARY ""
#endif

namespace kiln::compiler {

namespace {

/// Where the plugin is: next to the executable (the build tree, an install's bin/), else in
/// ../lib (scripts/bundle.sh's libexec/ + lib/ layout).
struct PluginPlace {
    std::string path;   ///< empty when neither place has it
    std::string looked; ///< the places, for the message
};

PluginPlace find_plugin() {
    PluginPlace place;
    std::error_code ec;
    const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) {
        place.looked = "the executable's folder (/proc/self/exe unreadable: " + ec.message() + ")";
        return place;
    }
    const std::filesystem::path candidates[] = {exe.parent_path() / kImagePluginFile,
                                                exe.parent_path().parent_path() / "lib" / kImagePluginFile};
    for (const auto& candidate : candidates) {
        place.looked += (place.looked.empty() ? "" : " and ") + candidate.string();
        if (place.path.empty() && std::filesystem::is_regular_file(candidate, ec)) place.path = candidate.string();
    }
    return place;
}

/// The plugin's place, found once.
const PluginPlace& plugin_place() {
    static const PluginPlace place = find_plugin();
    return place;
}

struct LoadedPlugin {
    const ImageDecoderPlugin* table = nullptr;
    std::string problem; ///< why there is no table, for every image's message
};

LoadedPlugin load_plugin() {
    LoadedPlugin loaded;
    const std::string& path = plugin_place().path;
    const std::string fix = " (kiln-compile decodes images with its OpenImageIO plugin " + std::string(kImagePluginFile) +
                            ", installed next to it)";
    if (path.empty()) {
        loaded.problem = "the image decoder plugin is missing: looked for " + plugin_place().looked + fix;
        return loaded;
    }
    // Never closed: decoded images and OpenImageIO's own state live until the process ends.
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
        const char* why = ::dlerror();
        loaded.problem = "cannot load the image decoder plugin " + path + ": " + (why ? why : "unknown error") + fix;
        return loaded;
    }
    auto entry = reinterpret_cast<ImagePluginEntry>(::dlsym(handle, kImagePluginEntry));
    const ImageDecoderPlugin* table = entry ? entry() : nullptr;
    if (table == nullptr) {
        loaded.problem = path + " is not a Kiln image decoder plugin (no " + kImagePluginEntry + ")" + fix;
    } else if (table->abi != kImagePluginAbi || table->table_size != sizeof(ImageDecoderPlugin) ||
               table->decode_image == nullptr || table->decode_float_image == nullptr) {
        loaded.problem = path + " belongs to another build of kiln-compile (plugin ABI " + std::to_string(table->abi) +
                         ", expected " + std::to_string(kImagePluginAbi) + ")" + fix;
    } else {
        loaded.table = table;
    }
    return loaded;
}

/// The plugin, loaded on first use (thread-safe: textures are decoded on several threads).
const LoadedPlugin& plugin() {
    static const LoadedPlugin loaded = load_plugin();
    return loaded;
}

/// Mixes what identifies a file's content as installed (its resolved path, size and modification
/// time) into `seed`, without reading it: OpenImageIO's library is 10 MB.
uint64_t mix_file_identity(const char* path, uint64_t seed) {
    char resolved[PATH_MAX];
    struct stat st {};
    if (path[0] == '\0' || ::realpath(path, resolved) == nullptr || ::stat(resolved, &st) != 0)
        return format::xxhash64("missing", 7, seed);
    const int64_t fields[] = {static_cast<int64_t>(st.st_size), static_cast<int64_t>(st.st_mtim.tv_sec),
                              static_cast<int64_t>(st.st_mtim.tv_nsec)};
    seed = format::xxhash64(resolved, std::char_traits<char>::length(resolved), seed);
    return format::xxhash64(fields, sizeof(fields), seed);
}

} // namespace

/// The plugin's identity without reading it where it can (stable_file_identity: device, inode,
/// size, modification and status-change times, as the compiler's own build id in compile_cache.cpp;
/// reading and hashing its 1.8 MB was 6 % of a warm DamagedHelmet compile), else its bytes (a
/// plugin changed within the last 2 s).
uint64_t image_decoder_id() {
    static const uint64_t id = [] {
        const std::string& path = plugin_place().path;
        FileIdentity identity;
        if (!path.empty() && stable_file_identity(path, identity))
            return mix_file_identity(KILN_OIIO_LIBRARY, format::xxhash64(&identity, sizeof(identity), 1));
        std::vector<uint8_t> bytes;
        if (path.empty() || !read_whole_file(path, bytes)) return uint64_t{0};
        return mix_file_identity(KILN_OIIO_LIBRARY, format::xxhash64(bytes.data(), bytes.size()));
    }();
    return id;
}

Status decode_image(std::span<const uint8_t> encoded, const std::string& name_hint, const std::string& where,
                    DecodedImage& out, size_t max_texels) {
    const LoadedPlugin& p = plugin();
    if (p.table == nullptr) return Status::error(where + ": cannot decode image '" + name_hint + "': " + p.problem);
    return p.table->decode_image(encoded, name_hint, where, out, max_texels);
}

Status decode_float_image(const std::string& path, const std::string& what, uint32_t& width, uint32_t& height,
                          int& channels, std::vector<float>& texels) {
    const LoadedPlugin& p = plugin();
    if (p.table == nullptr) return Status::error(path + ": cannot read " + what + ": " + p.problem);
    return p.table->decode_float_image(path, what, width, height, channels, texels);
}

} // namespace kiln::compiler
