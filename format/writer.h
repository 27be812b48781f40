#pragma once
/// \file
/// Lays out and writes `.kiln` files. Writing is atomic: a temporary file beside the target,
/// fsync, rename. A failed write leaves no file behind.

#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace kiln::format {

/// Builds the string table; equal strings share one id. Id 0 is the empty string.
class StringTableBuilder {
  public:
    StringTableBuilder();
    uint32_t add(std::string_view s);
    const std::vector<uint8_t>& bytes() const { return bytes_; }

  private:
    std::vector<uint8_t> bytes_;
    std::unordered_map<std::string, uint32_t> ids_;
};

class KilnWriter {
  public:
    /// Adds a section; the bytes are copied. `compression` Zstd compresses it when written.
    void add_section(SectionKind kind, const void* data, uint64_t element_count,
                     uint32_t element_stride, uint32_t flags = kSectionRequired,
                     Compression compression = Compression::None);
    /// Adds a section of raw bytes of an arbitrary kind (tests: unknown kinds).
    void add_raw_section(uint32_t kind, std::span<const uint8_t> bytes, uint64_t element_count,
                         uint32_t element_stride, uint32_t flags, Compression compression);
    template <class T>
    void add(SectionKind kind, std::span<const T> elements, uint32_t flags = kSectionRequired,
             Compression compression = Compression::None) {
        add_section(kind, elements.data(), elements.size(), sizeof(T), flags, compression);
    }

    /// Serialises the whole file image (zstd level `zstd_level` for compressed sections).
    Status to_bytes(std::vector<uint8_t>& out, int zstd_level = 3) const;
    /// Writes the file atomically.
    Status write(const std::string& path, int zstd_level = 3) const;

  private:
    struct Pending {
        uint32_t kind;
        uint32_t flags;
        uint32_t compression;
        uint32_t stride;
        uint64_t count;
        std::vector<uint8_t> bytes;
    };
    std::vector<Pending> sections_;
};

/// Writes `bytes` to `path` atomically (temporary file in the same directory, fsync, rename).
/// Used for every output Kiln writes.
Status write_file_atomically(const std::string& path, std::span<const uint8_t> bytes);

} // namespace kiln::format
