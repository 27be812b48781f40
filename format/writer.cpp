#include "format/writer.h"

#include "format/checksum.h"
#include "format/reader.h"

#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <filesystem>
#include <unistd.h>

namespace kiln::format {

namespace {

uint64_t align_up(uint64_t v, uint64_t a) { return (v + a - 1) / a * a; }

/// Writes all of `data` to `fd`, retrying short writes.
bool write_all(int fd, const uint8_t* data, size_t size) {
    while (size > 0) {
        const ssize_t n = ::write(fd, data, size);
        if (n < 0) {
            if (errno == EINTR) continue;
            return false;
        }
        data += n;
        size -= static_cast<size_t>(n);
    }
    return true;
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
    Pending s;
    s.kind = kind;
    s.flags = flags;
    s.compression = static_cast<uint32_t>(compression);
    s.stride = element_stride;
    s.count = element_count;
    s.bytes.assign(bytes.begin(), bytes.end());
    sections_.push_back(std::move(s));
}

Status KilnWriter::to_bytes(std::vector<uint8_t>& out, int zstd_level) const {
    // Stored bytes of each section (compressed where asked and where it pays).
    std::vector<std::vector<uint8_t>> stored(sections_.size());
    std::vector<SectionEntry> table(sections_.size());
    for (size_t i = 0; i < sections_.size(); ++i) {
        const Pending& s = sections_[i];
        SectionEntry& e = table[i];
        e = SectionEntry{};
        e.kind = s.kind;
        e.flags = s.flags;
        e.uncompressed_size = s.bytes.size();
        e.element_count = s.count;
        e.element_stride = s.stride;
        e.compression = static_cast<uint32_t>(Compression::None);
        if (s.compression == static_cast<uint32_t>(Compression::Zstd) && !s.bytes.empty()) {
            std::vector<uint8_t> c(ZSTD_compressBound(s.bytes.size()));
            const size_t n = ZSTD_compress(c.data(), c.size(), s.bytes.data(), s.bytes.size(),
                                           zstd_level);
            if (ZSTD_isError(n)) {
                return Status::error(std::string("zstd compression failed for section ") +
                                     section_kind_name(s.kind) + ": " + ZSTD_getErrorName(n));
            }
            if (n < s.bytes.size()) { // keep it uncompressed when compression does not pay
                c.resize(n);
                stored[i] = std::move(c);
                e.compression = static_cast<uint32_t>(Compression::Zstd);
            }
        }
        const std::vector<uint8_t>& bytes =
            e.compression == static_cast<uint32_t>(Compression::Zstd) ? stored[i] : s.bytes;
        e.stored_size = bytes.size();
        e.checksum = xxhash64(bytes.data(), bytes.size());
        e.alignment = static_cast<uint32_t>(bytes.size() >= kLargeSectionBytes ? kPageAlignment
                                                                               : kSectionAlignment);
    }

    // Layout: header, table, then sections in order, each aligned.
    uint64_t cursor = sizeof(FileHeader);
    const uint64_t table_offset = align_up(cursor, kSectionAlignment);
    cursor = table_offset + table.size() * sizeof(SectionEntry);
    for (SectionEntry& e : table) {
        cursor = align_up(cursor, e.alignment);
        e.offset = cursor;
        cursor += e.stored_size;
    }
    const uint64_t file_size = align_up(cursor, kSectionAlignment);

    out.assign(file_size, 0);
    for (size_t i = 0; i < table.size(); ++i) {
        const std::vector<uint8_t>& bytes =
            table[i].compression == static_cast<uint32_t>(Compression::Zstd) ? stored[i]
                                                                             : sections_[i].bytes;
        if (!bytes.empty()) std::memcpy(out.data() + table[i].offset, bytes.data(), bytes.size());
    }
    if (!table.empty()) {
        std::memcpy(out.data() + table_offset, table.data(), table.size() * sizeof(SectionEntry));
    }

    FileHeader h{};
    std::memcpy(h.magic, kMagic, sizeof(kMagic));
    h.version_major = kVersionMajor;
    h.version_minor = kVersionMinor;
    h.header_size = sizeof(FileHeader);
    h.file_size = file_size;
    h.section_count = static_cast<uint32_t>(table.size());
    h.section_entry_size = sizeof(SectionEntry);
    h.section_table_offset = table_offset;
    h.section_table_checksum = xxhash64(out.data() + table_offset, table.size() * sizeof(SectionEntry));
    h.header_checksum = xxhash64(&h, offsetof(FileHeader, header_checksum));
    std::memcpy(out.data(), &h, sizeof(h));
    return Status::success();
}

Status KilnWriter::write(const std::string& path, int zstd_level) const {
    std::vector<uint8_t> image;
    KILN_TRY(to_bytes(image, zstd_level));
    return write_file_atomically(path, image);
}

Status write_file_atomically(const std::string& path, std::span<const uint8_t> bytes) {
    namespace fs = std::filesystem;
    const fs::path target(path);
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    std::string tmpl = (dir / ("." + target.filename().string() + ".tmp-XXXXXX")).string();
    const int fd = ::mkstemp(tmpl.data());
    if (fd < 0) {
        return Status::error(path + ": cannot create a temporary file in " + dir.string() + ": " +
                             std::strerror(errno));
    }
    auto fail = [&](const char* what) {
        const int err = errno;
        ::close(fd);
        ::unlink(tmpl.c_str());
        return Status::error(path + ": " + what + ": " + std::strerror(err));
    };
    if (!write_all(fd, bytes.data(), bytes.size())) return fail("write failed");
    if (::fsync(fd) != 0) return fail("fsync failed");
    if (::fchmod(fd, 0644) != 0) return fail("chmod failed");
    if (::close(fd) != 0) {
        const int err = errno;
        ::unlink(tmpl.c_str());
        return Status::error(path + ": close failed: " + std::strerror(err));
    }
    if (::rename(tmpl.c_str(), path.c_str()) != 0) {
        const int err = errno;
        ::unlink(tmpl.c_str());
        return Status::error(path + ": rename failed: " + std::strerror(err));
    }
    // Make the rename durable.
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
    return Status::success();
}

} // namespace kiln::format
