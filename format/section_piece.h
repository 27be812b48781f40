#pragma once
/// \file
/// SectionPiece: a span of bytes that may also be found in an open file (format/writer.h).

#include <cstdint>
#include <span>

namespace kiln::format {

/// One piece of a section's bytes (KilnWriter::add_pieces): in memory, and possibly also in an
/// open file, from which write() then copies them instead. For bytes that are a mapped file (a
/// compile cache entry): write(2) from a file mapping ran at a fifth of the speed of write(2)
/// from ordinary memory and varied 4x on the 2-core VM (128 MiB: 0.055-0.24 s), while reading the
/// file in chunks into a small buffer and writing that ran steadily at 0.031-0.037 s.
struct SectionPiece {
    std::span<const uint8_t> bytes; ///< always set: compression, to_bytes and streams read these
    int fd = -1;                    ///< >= 0: `bytes` are also this file's bytes at `offset`
    uint64_t offset = 0;
    SectionPiece() = default;
    SectionPiece(std::span<const uint8_t> b) : bytes(b) {} // NOLINT: a plain span is a piece
    SectionPiece(std::span<const uint8_t> b, int file, uint64_t at) : bytes(b), fd(file), offset(at) {}
};

} // namespace kiln::format
