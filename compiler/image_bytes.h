#pragma once
/// \file
/// What Kiln checks and changes in encoded image bytes before OpenImageIO 2.4 (Debian 12) sees
/// them, each for a fault the image fuzz target found in that library (docs/fuzzing.md):
/// - the reader is chosen from the bytes' signature among the formats Kiln decodes, never from a
///   file name or MIME type, and OpenImageIO does not fall back to its ~30 other readers (RLA,
///   DICOM, FFmpeg, ...) when the chosen one refuses the bytes (finding 13);
/// - RLE-compressed BMPs are refused: OpenImageIO's RLE decoder allocates the declared image in
///   `open` and writes past its buffers on malformed runs (finding 13);
/// - PNG chunks that claim more bytes than the file has are refused (finding 12);
/// - embedded ICC colour profiles are removed: OpenImageIO reads past the end of its buffer while
///   decoding a malformed one (finding 8), and Kiln has no use for profiles: glTF defines colour
///   textures as sRGB and data textures as linear.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace kiln::compiler {

/// The encoded formats Kiln decodes textures from.
enum class ImageFormat { png, jpeg, bmp, hdr, webp };

/// A file name whose extension makes OpenImageIO pick the reader of `format` ("image.png", ...).
const char* reader_file_name(ImageFormat format);

/// Picks the format of `encoded` from its signature and refuses, with `problem` saying why, bytes
/// Kiln does not hand to OpenImageIO: an unknown signature, a PNG chunk past the end of the file,
/// an RLE-compressed BMP. False when refused.
bool check_encoded_image(std::span<const uint8_t> encoded, ImageFormat& format, std::string& problem);

/// `encoded` without its PNG iCCP chunks or JPEG APP2 "ICC_PROFILE" segments. Every other byte is
/// kept in order, so chunk CRCs stay valid; where the chunk or segment structure stops making sense
/// the rest is copied unchanged (the decoder reports it). Returns false, leaving `out` untouched,
/// when there was nothing to remove (not PNG/JPEG, or no profile).
bool strip_icc_profiles(std::span<const uint8_t> encoded, std::vector<uint8_t>& out);

/// True when `encoded` is a PNG with a chunk, before IEND, whose declared length runs past the
/// end of the bytes; `problem` then names the chunk and where it is. libpng allocates and zeroes a
/// text chunk's declared length before reading it, so such a chunk in a 310-byte file cost 1.3 GB
/// and seconds inside OpenImageIO before the read error.
bool png_chunk_past_end(std::span<const uint8_t> encoded, std::string& problem);

} // namespace kiln::compiler
