#pragma once
/// \file
/// Opens a `.kiln` file: memory-maps it (read-only, RAII), validates every header field, table row,
/// checksum, offset, count and index, and hands out typed read-only spans of the sections without
/// copying (zstd-compressed sections are decompressed once, into memory owned by the KilnFile).

#include "format/kiln_format.h"
#include "format/status.h"

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace kiln::format {

/// A read-only file mapping, unmapped on destruction.
class MappedFile {
  public:
    MappedFile() = default;
    ~MappedFile();
    MappedFile(const MappedFile&) = delete;
    MappedFile& operator=(const MappedFile&) = delete;
    MappedFile(MappedFile&& other) noexcept;
    MappedFile& operator=(MappedFile&& other) noexcept;

    static Status open(const std::string& path, MappedFile& out);
    std::span<const uint8_t> bytes() const { return {data_, size_}; }

  private:
    void reset();
    const uint8_t* data_ = nullptr;
    size_t size_ = 0;
};

/// A validated `.kiln` file.
class KilnFile {
  public:
    /// Maps and validates `path`. On failure the message names the file and what is wrong.
    static Status open(const std::string& path, KilnFile& out);
    /// Validates an in-memory image of a file (tests, fuzzing). `name` is used in messages.
    static Status from_bytes(std::vector<uint8_t> bytes, const std::string& name, KilnFile& out);

    const std::string& path() const { return path_; }
    const FileHeader& header() const { return *reinterpret_cast<const FileHeader*>(bytes_.data()); }
    std::span<const SectionEntry> sections() const { return table_; }
    std::span<const uint8_t> file_bytes() const { return bytes_; }

    /// The first section of `kind`, or nullptr.
    const SectionEntry* find(SectionKind kind) const;
    /// The uncompressed bytes of the first section of `kind` (empty when absent).
    std::span<const uint8_t> section_bytes(SectionKind kind) const;
    /// The section of `kind` as elements of T (empty when absent). The stride was validated.
    template <class T> std::span<const T> section(SectionKind kind) const {
        const std::span<const uint8_t> b = section_bytes(kind);
        return {reinterpret_cast<const T*>(b.data()), b.size() / sizeof(T)};
    }

    const SceneSettings& settings() const { return section<SceneSettings>(SectionKind::SceneSettings)[0]; }
    /// A string of the string table; "" for kNone. Ids were validated.
    const char* string(uint32_t id) const;

  private:
    Status load(const std::string& name);

    std::string path_;
    MappedFile mapping_;
    std::vector<uint8_t> owned_; ///< the file image when built from bytes
    std::span<const uint8_t> bytes_;
    std::span<const SectionEntry> table_;
    /// Per table row: where its uncompressed bytes are (mapping or decompressed_).
    std::vector<std::span<const uint8_t>> views_;
    std::vector<std::unique_ptr<uint8_t[]>> decompressed_;
};

/// Name of a section kind for messages ("BvhNodes"), or "unknown(N)".
std::string section_kind_name(uint32_t kind);

} // namespace kiln::format
