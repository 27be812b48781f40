#pragma once
/// \file
/// SectionPiece: a span of bytes that may also be found in an open file (format/writer.h).

#include <cstdint>
#include <functional>
#include <span>

namespace kiln::format {

/// Rewrites whole elements of a piece as they are written: `bytes` are the piece's bytes from
/// `offset` (a multiple of the piece's rewrite_stride), changed in place.
using PieceRewrite = std::function<void(uint64_t offset, std::span<uint8_t> bytes)>;

/// One piece of a section's bytes (KilnWriter::add_pieces): in memory, and possibly also in an
/// open file, from which write() then copies them instead. For bytes that are a mapped file (a
/// compile cache entry): write(2) from a file mapping ran at a fifth of the speed of write(2)
/// from ordinary memory and varied 4x on the 2-core VM (128 MiB: 0.055-0.24 s), while reading the
/// file in chunks into a small buffer and writing that ran steadily at 0.031-0.037 s.
///
/// A piece with a `rewrite` is stored as its bytes passed through it, a chunk of whole elements
/// at a time (copied out of memory or read from the file into the writer's buffer first): for an
/// array whose file form is the kept one rebased, such as a bottom-level tree whose node indices
/// the file stores absolute, written without a rebased copy of the whole array.
struct SectionPiece {
    std::span<const uint8_t> bytes; ///< always set: compression, to_bytes and streams read these
    int fd = -1;                    ///< >= 0: `bytes` are also this file's bytes at `offset`
    uint64_t offset = 0;
    PieceRewrite rewrite;           ///< empty: stored as they are
    uint32_t rewrite_stride = 1;    ///< the element size `rewrite` works in (a chunk holds whole ones)
    SectionPiece() = default;
    SectionPiece(std::span<const uint8_t> b) : bytes(b) {} // NOLINT: a plain span is a piece
    SectionPiece(std::span<const uint8_t> b, int file, uint64_t at) : bytes(b), fd(file), offset(at) {}
};

} // namespace kiln::format
