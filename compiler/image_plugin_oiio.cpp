/// \file
/// The entry of libkiln_image_oiio.so: hands kiln-compile the OpenImageIO decoders of
/// image_decode_oiio.cpp (compiled into the plugin with hidden visibility, so they never bind to
/// the executable's functions of the same names).

#include "compiler/image_plugin_abi.h"

namespace {

const kiln::compiler::ImageDecoderPlugin kTable = [] {
    kiln::compiler::ImageDecoderPlugin table;
    table.decode_image = &kiln::compiler::decode_image;
    table.decode_float_image = &kiln::compiler::decode_float_image;
    return table;
}();

} // namespace

extern "C" __attribute__((visibility("default"))) const kiln::compiler::ImageDecoderPlugin* kiln_image_decoder_plugin() {
    return &kTable;
}
