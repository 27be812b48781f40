#include "format/writer.h"

#include "format/checksum.h"
#include "format/reader.h"

#include <zstd.h>

#define XXH_INLINE_ALL // the streaming form of the section checksum, for sections in pieces
#include <xxhash.h>

#include <cstring>

namespace kiln::format {

namespace {

uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

uint64_t total_size(const std::vector<std::span<const uint8_t>>& parts) {
    uint64_t n = 0;
    for (const std::span<const uint8_t> p : parts) n += p.size();
    return n;
}

/// The section checksum (format/checksum.h's xxHash64, seed 0) over `parts` as if joined.
uint64_t checksum_of(const std::vector<std::span<const uint8_t>>& parts) {
    if (parts.size() == 1) return xxhash64(parts[0].data(), parts[0].size());
    XXH64_state_t state;
    XXH64_reset(&state, 0);
    for (const std::span<const uint8_t> p : parts) XXH64_update(&state, p.data(), p.size());
    return XXH64_digest(&state);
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

void KilnWriter::add_pieces(SectionKind kind, std::vector<std::span<const uint8_t>> pieces, uint64_t element_count,
                            uint32_t element_stride, uint32_t flags, Compression compression) {
    Pending s{static_cast<uint32_t>(kind), flags, static_cast<uint32_t>(compression), element_stride, element_count,
              {}, {}, {}, std::move(pieces)};
    sections_.push_back(std::move(s));
}

std::vector<std::span<const uint8_t>> KilnWriter::Pending::parts() const {
    if (!pieces.empty()) return pieces;
    return {view.data() ? view : std::span<const uint8_t>(owned)};
}

void KilnWriter::add_view_bytes(uint32_t kind, std::span<const uint8_t> bytes, uint64_t element_count,
                                uint32_t element_stride, uint32_t flags, Compression compression) {
    sections_.push_back({kind, flags, static_cast<uint32_t>(compression), element_stride,
                         element_count, {}, bytes, {}, {}});
}

Status KilnWriter::layout(Layout& out, int zstd_level) const {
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
            if (out.stored[i].size() > 1) {
                joined.reserve(raw_size);
                for (const std::span<const uint8_t> p : out.stored[i]) joined.insert(joined.end(), p.begin(), p.end());
            }
            const std::span<const uint8_t> raw = joined.empty() ? out.stored[i][0] : std::span<const uint8_t>(joined);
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
        e.checksum = checksum_of(out.stored[i]);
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
    h.section_table_checksum = xxhash64(out.table.data(), out.table.size() * sizeof(SectionEntry));
    h.header_checksum = xxhash64(&h, offsetof(FileHeader, header_checksum));
    return Status::success();
}

Status KilnWriter::to_bytes(std::vector<uint8_t>& out, int zstd_level) const {
    Layout l;
    KILN_TRY(layout(l, zstd_level));
    out.assign(l.header.file_size, 0);
    std::memcpy(out.data(), &l.header, sizeof(l.header));
    if (!l.table.empty()) {
        std::memcpy(out.data() + l.header.section_table_offset, l.table.data(),
                    l.table.size() * sizeof(SectionEntry));
    }
    for (size_t i = 0; i < l.table.size(); ++i) {
        uint64_t at = l.table[i].offset;
        for (const std::span<const uint8_t> p : l.stored[i]) {
            if (!p.empty()) std::memcpy(out.data() + at, p.data(), p.size());
            at += p.size();
        }
    }
    return Status::success();
}

Status KilnWriter::write(const std::string& path, int zstd_level, uint64_t* file_bytes) const {
    Layout l;
    KILN_TRY(layout(l, zstd_level));
    AtomicFile f;
    KILN_TRY(f.open(path, Durability::RenameOnly)); // rebuildable: no fsync (output_file.h)
    f.reserve(l.header.file_size);
    KILN_TRY(f.write({reinterpret_cast<const uint8_t*>(&l.header), sizeof(l.header)}));
    uint64_t cursor = sizeof(l.header);
    KILN_TRY(f.write_zeros(l.header.section_table_offset - cursor));
    KILN_TRY(f.write({reinterpret_cast<const uint8_t*>(l.table.data()), l.table.size() * sizeof(SectionEntry)}));
    cursor = l.header.section_table_offset + l.table.size() * sizeof(SectionEntry);
    for (size_t i = 0; i < l.table.size(); ++i) {
        KILN_TRY(f.write_zeros(l.table[i].offset - cursor));
        for (const std::span<const uint8_t> p : l.stored[i]) KILN_TRY(f.write(p));
        cursor = l.table[i].offset + l.table[i].stored_size;
    }
    KILN_TRY(f.write_zeros(l.header.file_size - cursor));
    KILN_TRY(f.commit());
    if (file_bytes != nullptr) *file_bytes = l.header.file_size;
    return Status::success();
}

} // namespace kiln::format
