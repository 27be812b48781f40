#pragma once
/// \file
/// Lays out and writes `.kiln` files. Writing goes through AtomicFile (format/output_file.h): a
/// temporary file beside the target, renamed onto it without fsync (Durability::RenameOnly: a .kiln
/// is rebuilt from its scene, as a linker's output is); a failed write leaves no file behind.

#include "format/kiln_format.h"
#include "format/output_file.h"
#include "format/section_piece.h"
#include "format/status.h"

#include <cstdint>
#include <functional>
#include <memory>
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
    /// Adds a section WITHOUT copying: `elements` must stay alive and unchanged until the last
    /// to_bytes / write. For the large geometry arrays, so a compile holds them once.
    template <class T>
    void add_view(SectionKind kind, std::span<const T> elements, uint32_t flags = kSectionRequired,
                  Compression compression = Compression::None) {
        add_view_bytes(static_cast<uint32_t>(kind),
                       {reinterpret_cast<const uint8_t*>(elements.data()), elements.size_bytes()},
                       elements.size(), sizeof(T), flags, compression);
    }

    /// Adds a section that takes `elements` over WITHOUT copying (moved in, kept until the writer
    /// goes): for arrays built only to be written (combined trees, texture and environment blobs).
    template <class T>
    void add_owned(SectionKind kind, std::vector<T>&& elements, uint32_t flags = kSectionRequired,
                   Compression compression = Compression::None) {
        auto kept = std::make_shared<const std::vector<T>>(std::move(elements));
        add_view(kind, std::span<const T>(*kept), flags, compression);
        sections_.back().keep_alive = std::move(kept);
    }

    /// Adds a section made of `pieces`, in order, WITHOUT copying them together (a blob of many
    /// arrays, e.g. every texture's mip chain): each must stay alive and unchanged until the last
    /// to_bytes / write. A compressed one is joined first (zstd takes one buffer).
    void add_pieces(SectionKind kind, std::vector<SectionPiece> pieces, uint64_t element_count,
                    uint32_t element_stride, uint32_t flags = kSectionRequired,
                    Compression compression = Compression::None);

    /// Keeps `object` alive as long as the writer: for what views and pieces of several sections
    /// point into (arrays built only to be written).
    void keep(std::shared_ptr<const void> object) { kept_.push_back(std::move(object)); }

    /// Serialises the whole file image (zstd level `zstd_level` for compressed sections).
    Status to_bytes(std::vector<uint8_t>& out, int zstd_level = 3) const;
    /// Writes the file atomically, streaming the sections (no whole-file image in memory); a regular
    /// file's checksums are computed as its sections are written, its header and table last.
    /// `file_bytes` receives the size written. `keep`, when given, decides whether what was
    /// written stands: it runs before a regular file is committed (a failure leaves no file) and
    /// before a stream's first byte, and its failure is write's.
    Status write(const std::string& path, int zstd_level = 3, uint64_t* file_bytes = nullptr,
                 const std::function<Status()>& keep = {}) const;

  private:
    struct Pending {
        uint32_t kind;
        uint32_t flags;
        uint32_t compression;
        uint32_t stride;
        uint64_t count;
        std::vector<uint8_t> owned;     ///< copied bytes, or
        std::span<const uint8_t> view;  ///< the caller's bytes (add_view), or
        std::shared_ptr<const void> keep_alive; ///< the moved-in array `view` points into (add_owned), or
        std::vector<SectionPiece> pieces; ///< the caller's bytes in order (add_pieces)
        /// The section's bytes, one per piece.
        std::vector<SectionPiece> parts() const;
    };
    /// The file's layout: header, table, and the bytes each section stores.
    struct Layout {
        FileHeader header{};
        std::vector<SectionEntry> table;
        std::vector<std::vector<uint8_t>> compressed; ///< per section, empty when stored raw
        std::vector<std::vector<SectionPiece>> stored; ///< per section, its pieces
    };
    void add_view_bytes(uint32_t kind, std::span<const uint8_t> bytes, uint64_t element_count,
                        uint32_t element_stride, uint32_t flags, Compression compression);
    /// Lays the file out; `checksums` false leaves every checksum 0 (write fills them in).
    Status layout(Layout& out, int zstd_level, bool checksums) const;
    /// Sets the header's table and header checksums (the table's section checksums first).
    static void seal(Layout& l);

    std::vector<Pending> sections_;
    std::vector<std::shared_ptr<const void>> kept_;
};

} // namespace kiln::format
