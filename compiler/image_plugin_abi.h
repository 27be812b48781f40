#pragma once
/// \file
/// The contract between kiln-compile and its image decoder plugin, libkiln_image_oiio.so (the
/// OpenImageIO decoder, image_decode_oiio.cpp, built as a module). kiln-compile does not link
/// OpenImageIO: loading its ~260 shared libraries took 0.43 s of every run, more than a whole warm
/// compile of most scenes, so image_decode_plugin.cpp dlopen()s the plugin the first time a scene
/// needs an image decoded that the compile cache does not hold. The plugin is built from the same
/// tree with the same compiler, so the table passes C++ types; kImagePluginAbi guards against a
/// plugin left over from another build of a different table.

#include "compiler/image_decode.h"

namespace kiln::compiler {

/// Bumped whenever ImageDecoderPlugin or the meaning of its functions changes.
inline constexpr uint32_t kImagePluginAbi = 2; // 2: DecodedImage::view and backing

/// The plugin's file name, looked for next to the executable and in ../lib (the bundle layout).
inline constexpr const char* kImagePluginFile = "libkiln_image_oiio.so";

/// The one symbol the plugin exports (extern "C", so dlsym finds it by this name).
inline constexpr const char* kImagePluginEntry = "kiln_image_decoder_plugin";

/// What the plugin's entry returns: its decoders, with image_decode.h's meanings.
struct ImageDecoderPlugin {
    uint32_t abi = kImagePluginAbi;
    uint32_t table_size = sizeof(ImageDecoderPlugin);
    Status (*decode_image)(std::span<const uint8_t> encoded, const std::string& name_hint, const std::string& where,
                           DecodedImage& out, size_t max_texels) = nullptr;
    Status (*decode_float_image)(const std::string& path, const std::string& what, uint32_t& width,
                                 uint32_t& height, int& channels, std::vector<float>& texels) = nullptr;
};

/// The entry's type.
using ImagePluginEntry = const ImageDecoderPlugin* (*)();

} // namespace kiln::compiler
