#include "format/writer.h"

#include "format/checksum.h"
#include "format/reader.h"

#include <zstd.h>

#define XXH_INLINE_ALL // the streaming form of the section checksum, for sections in pieces
#include <xxhash.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <unistd.h>

namespace kiln::format {

namespace {

/// What KilnWriter::write hashes and then writes at a time: about a core's L2 cache. 1 MiB (256
/// KiB until 2026-12-22): in kiln-compile a buffer this size is a huge-page mapping
/// (compiler/huge_page_heap.cpp), and pread into it and write(2) out of it took the write of a
/// warm dragons7m compile (48.6 MiB, most of it pieces read from cache entries) from 0.0187 to
/// 0.0161 s on the 2-core VM (21 interleaved runs), where a 1 MiB buffer of 4 KiB pages took
/// 0.0199 s and 512 KiB ones 0.0190 s.
constexpr size_t kWriteChunkBytes = size_t{1024} << 10;

uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

uint64_t total_size(const std::vector<SectionPiece>& parts) {
    uint64_t n = 0;
    for (const SectionPiece& p : parts) n += p.bytes.size();
    return n;
}

/// Reads `size` bytes of `fd` at `offset` into `out`; false on an error or a short file.
bool read_exactly(int fd, uint64_t offset, uint8_t* out, size_t size) {
    while (size > 0) {
        const ssize_t n = ::pread(fd, out, size, static_cast<off_t>(offset));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        out += n;
        size -= static_cast<size_t>(n);
        offset += static_cast<uint64_t>(n);
    }
    return true;
}

/// kWriteChunkBytes, cut to whole elements for a piece with a rewrite.
size_t chunk_bytes(const SectionPiece& piece) {
    if (!piece.rewrite || piece.rewrite_stride <= 1) return kWriteChunkBytes;
    return std::max<size_t>(1, kWriteChunkBytes / piece.rewrite_stride) * piece.rewrite_stride;
}

/// Calls `use` with the stored bytes of `piece` in order, a chunk (at most chunk_bytes) at a
/// time: read from the piece's file when `from_file` and it names one (its bytes in memory where
/// that read fails: they are the same bytes), then passed through its rewrite, if any, in
/// `buffer`. Stops at the first failure of `use`.
template <class Use>
Status for_each_chunk(const SectionPiece& piece, bool from_file, std::vector<uint8_t>& buffer, Use&& use) {
    const std::span<const uint8_t> bytes = piece.bytes;
    const bool file = from_file && piece.fd >= 0;
    const size_t step = chunk_bytes(piece);
    if ((file || piece.rewrite) && buffer.size() < step) buffer.resize(step);
    for (size_t at = 0; at < bytes.size(); at += step) {
        const size_t n = std::min(step, bytes.size() - at);
        std::span<const uint8_t> chunk = bytes.subspan(at, n);
        if (file && read_exactly(piece.fd, piece.offset + at, buffer.data(), n)) chunk = {buffer.data(), n};
        if (piece.rewrite) {
            if (chunk.data() != buffer.data()) std::memcpy(buffer.data(), chunk.data(), n);
            piece.rewrite(at, std::span<uint8_t>(buffer.data(), n));
            chunk = {buffer.data(), n};
        }
        KILN_TRY(use(chunk));
    }
    return Status::success();
}

/// The section checksum (format/checksum.h's xxHash64, seed 0) over `parts` as if joined, from
/// memory.
uint64_t checksum_of(const std::vector<SectionPiece>& parts) {
    if (parts.size() == 1 && !parts[0].rewrite) return xxhash64(parts[0].bytes.data(), parts[0].bytes.size());
    XXH64_state_t state;
    XXH64_reset(&state, 0);
    std::vector<uint8_t> buffer;
    for (const SectionPiece& p : parts) {
        (void)for_each_chunk(p, false, buffer, [&](std::span<const uint8_t> chunk) {
            XXH64_update(&state, chunk.data(), chunk.size());
            return Status::success();
        });
    }
    return XXH64_digest(&state);
}

/// Writes `piece` to `f` in chunks, each hashed into `state` first (while it is in cache). A
/// piece in a file is read from there into `buffer` (kWriteChunkBytes); where that read fails,
/// its bytes in memory are written instead (they are the same bytes).
Status hash_and_write(const SectionPiece& piece, XXH64_state_t& state, std::vector<uint8_t>& buffer, AtomicFile& f) {
    return for_each_chunk(piece, true, buffer, [&](std::span<const uint8_t> chunk) {
        XXH64_update(&state, chunk.data(), chunk.size());
        return f.write(chunk);
    });
}

} // namespace

StringTableBuilder::StringTableBuilder() { add(""); }

uint32_t StringTableBuilder::add(std::string_view s) {
    const std::string key(s);
    if (const auto it = ids_.find(key); it != ids_.end()) return it->second;
    const auto id = static_cast<uint32_t>(bytes_.size());
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
    ids_.emplace(key, id);
    return id;
}

void KilnWriter::add_section(SectionKind kind, const void* data, uint64_t element_count,
                             uint32_t element_stride, uint32_t flags, Compression compression) {
    const auto* p = static_cast<const uint8_t*>(data);
    add_raw_section(static_cast<uint32_t>(kind),
                    std::span<const uint8_t>(p, element_count * element_stride), element_count,
                    element_stride, flags, compression);
}

void KilnWriter::add_raw_section(uint32_t kind, std::span<const uint8_t> bytes,
                                 uint64_t element_count, uint32_t element_stride, uint32_t flags,
                                 Compression compression) {
    Pending s{kind, flags, static_cast<uint32_t>(compression), element_stride, element_count, {}, {}, {}, {}};
    s.owned.assign(bytes.begin(), bytes.end());
    sections_.push_back(std::move(s));
}

void KilnWriter::add_pieces(SectionKind kind, std::vector<SectionPiece> pieces, uint64_t element_count,
                            uint32_t element_stride, uint32_t flags, Compression compression) {
    Pending s{static_cast<uint32_t>(kind), flags, static_cast<uint32_t>(compression), element_stride, element_count,
              {}, {}, {}, std::move(pieces)};
    sections_.push_back(std::move(s));
}

std::vector<SectionPiece> KilnWriter::Pending::parts() const {
    if (!pieces.empty()) return pieces;
    return {view.data() ? view : std::span<const uint8_t>(owned)};
}

void KilnWriter::add_view_bytes(uint32_t kind, std::span<const uint8_t> bytes, uint64_t element_count,
                                uint32_t element_stride, uint32_t flags, Compression compression) {
    sections_.push_back({kind, flags, static_cast<uint32_t>(compression), element_stride,
                         element_count, {}, bytes, {}, {}});
}

Status KilnWriter::layout(Layout& out, int zstd_level, bool checksums) const {
    out.table.assign(sections_.size(), SectionEntry{});
    out.compressed.assign(sections_.size(), {});
    out.stored.assign(sections_.size(), {});
    for (size_t i = 0; i < sections_.size(); ++i) {
        const Pending& s = sections_[i];
        out.stored[i] = s.parts();
        const uint64_t raw_size = total_size(out.stored[i]);
        SectionEntry& e = out.table[i];
        e.kind = s.kind;
        e.flags = s.flags;
        e.uncompressed_size = raw_size;
        e.element_count = s.count;
        e.element_stride = s.stride;
        e.compression = static_cast<uint32_t>(Compression::None);
        if (s.compression == static_cast<uint32_t>(Compression::Zstd) && raw_size != 0) {
            std::vector<uint8_t> joined; // zstd compresses one buffer
            if (out.stored[i].size() > 1 || out.stored[i][0].rewrite) {
                joined.reserve(raw_size);
                std::vector<uint8_t> buffer;
                for (const SectionPiece& p : out.stored[i]) {
                    (void)for_each_chunk(p, false, buffer, [&](std::span<const uint8_t> chunk) {
                        joined.insert(joined.end(), chunk.begin(), chunk.end());
                        return Status::success();
                    });
                }
            }
            const std::span<const uint8_t> raw = joined.empty() ? out.stored[i][0].bytes : std::span<const uint8_t>(joined);
            std::vector<uint8_t> c(ZSTD_compressBound(raw.size()));
            const size_t n = ZSTD_compress(c.data(), c.size(), raw.data(), raw.size(), zstd_level);
            if (ZSTD_isError(n)) {
                return Status::error(std::string("zstd compression failed for section ") +
                                     section_kind_name(s.kind) + ": " + ZSTD_getErrorName(n));
            }
            if (n < raw.size()) { // keep it uncompressed when compression does not pay
                c.resize(n);
                c.shrink_to_fit();
                out.compressed[i] = std::move(c);
                out.stored[i] = {std::span<const uint8_t>(out.compressed[i])};
                e.compression = static_cast<uint32_t>(Compression::Zstd);
            }
        }
        e.stored_size = total_size(out.stored[i]);
        if (checksums) e.checksum = checksum_of(out.stored[i]);
        e.alignment = static_cast<uint32_t>(e.stored_size >= kLargeSectionBytes ? kPageAlignment
                                                                                : kSectionAlignment);
    }

    // Header, table, then the sections in order, each aligned.
    const uint64_t table_offset = align_up(sizeof(FileHeader), kSectionAlignment);
    uint64_t cursor = table_offset + out.table.size() * sizeof(SectionEntry);
    for (SectionEntry& e : out.table) {
        cursor = align_up(cursor, e.alignment);
        e.offset = cursor;
        cursor += e.stored_size;
    }
    FileHeader& h = out.header;
    h = FileHeader{};
    std::memcpy(h.magic, kMagic, sizeof(kMagic));
    h.version_major = kVersionMajor;
    h.version_minor = kVersionMinor;
    h.header_size = sizeof(FileHeader);
    h.file_size = align_up(cursor, kSectionAlignment);
    h.section_count = static_cast<uint32_t>(out.table.size());
    h.section_entry_size = sizeof(SectionEntry);
    h.section_table_offset = table_offset;
    if (checksums) seal(out);
    return Status::success();
}

void KilnWriter::seal(Layout& l) {
    l.header.section_table_checksum = xxhash64(l.table.data(), l.table.size() * sizeof(SectionEntry));
    l.header.header_checksum = xxhash64(&l.header, offsetof(FileHeader, header_checksum));
}

Status KilnWriter::to_bytes(std::vector<uint8_t>& out, int zstd_level) const {
    Layout l;
    KILN_TRY(layout(l, zstd_level, true));
    out.assign(l.header.file_size, 0);
    std::memcpy(out.data(), &l.header, sizeof(l.header));
    if (!l.table.empty()) {
        std::memcpy(out.data() + l.header.section_table_offset, l.table.data(),
                    l.table.size() * sizeof(SectionEntry));
    }
    std::vector<uint8_t> buffer;
    for (size_t i = 0; i < l.table.size(); ++i) {
        uint64_t at = l.table[i].offset;
        for (const SectionPiece& p : l.stored[i]) {
            (void)for_each_chunk(p, false, buffer, [&](std::span<const uint8_t> chunk) {
                std::memcpy(out.data() + at, chunk.data(), chunk.size());
                at += chunk.size();
                return Status::success();
            });
        }
    }
    return Status::success();
}

Status KilnWriter::write(const std::string& path, int zstd_level, uint64_t* file_bytes,
                         const std::function<Status()>& keep) const {
    AtomicFile f;
    KILN_TRY(f.open(path, Durability::RenameOnly)); // rebuildable: no fsync (output_file.h)
    // A regular file gets each section's checksum while the section is written, one chunk at a
    // time (the hash reads the chunk from memory, write(2) then copies it from the cache: one pass
    // over the bytes instead of two), and its header and table last. A stream needs them first.
    const bool hash_while_writing = f.can_write_at();
    Layout l;
    KILN_TRY(layout(l, zstd_level, !hash_while_writing));
    f.reserve(l.header.file_size);
    const std::span<const uint8_t> header(reinterpret_cast<const uint8_t*>(&l.header), sizeof(l.header));
    const std::span<const uint8_t> table(reinterpret_cast<const uint8_t*>(l.table.data()),
                                         l.table.size() * sizeof(SectionEntry));
    uint64_t cursor = l.header.section_table_offset + table.size();
    std::vector<uint8_t> buffer; // for pieces read from their files
    if (hash_while_writing) {
        KILN_TRY(f.write_zeros(cursor)); // header and table, written once the checksums are known
    } else {
        if (keep) KILN_TRY(keep()); // a stream keeps every byte it is given
        KILN_TRY(f.write(header));
        KILN_TRY(f.write_zeros(l.header.section_table_offset - header.size()));
        KILN_TRY(f.write(table));
    }
    for (size_t i = 0; i < l.table.size(); ++i) {
        KILN_TRY(f.write_zeros(l.table[i].offset - cursor));
        if (hash_while_writing) {
            XXH64_state_t state;
            XXH64_reset(&state, 0);
            for (const SectionPiece& p : l.stored[i]) KILN_TRY(hash_and_write(p, state, buffer, f));
            l.table[i].checksum = XXH64_digest(&state);
        } else {
            for (const SectionPiece& p : l.stored[i])
                KILN_TRY(for_each_chunk(p, false, buffer, [&](std::span<const uint8_t> chunk) { return f.write(chunk); }));
        }
        cursor = l.table[i].offset + l.table[i].stored_size;
    }
    KILN_TRY(f.write_zeros(l.header.file_size - cursor));
    if (hash_while_writing) {
        seal(l);
        KILN_TRY(f.write_at(0, header));
        KILN_TRY(f.write_at(l.header.section_table_offset, table));
        if (keep) KILN_TRY(keep()); // before the file replaces anything
    }
    KILN_TRY(f.commit());
    if (file_bytes != nullptr) *file_bytes = l.header.file_size;
    return Status::success();
}

} // namespace kiln::format
