#include "format/reader.h"

#include "format/validate.h"

#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace kiln::format {

std::string section_kind_name(uint32_t kind) {
    switch (static_cast<SectionKind>(kind)) {
    case SectionKind::SceneSettings: return "SceneSettings";
    case SectionKind::Materials: return "Materials";
    case SectionKind::AnalyticPrimitives: return "AnalyticPrimitives";
    case SectionKind::TrianglePositions: return "TrianglePositions";
    case SectionKind::TriangleAttributes: return "TriangleAttributes";
    case SectionKind::BvhNodes: return "BvhNodes";
    case SectionKind::StringTable: return "StringTable";
    case SectionKind::Objects: return "Objects";
    case SectionKind::Lights: return "Lights";
    case SectionKind::BvhInfo: return "BvhInfo";
    case SectionKind::Textures: return "Textures";
    case SectionKind::TexturePixels: return "TexturePixels";
    case SectionKind::Environments: return "Environments";
    case SectionKind::EnvironmentData: return "EnvironmentData";
    case SectionKind::LightSampling: return "LightSampling";
    case SectionKind::WideBvhNodes: return "WideBvhNodes";
    case SectionKind::TriangleTangents: return "TriangleTangents";
    case SectionKind::TriangleColors: return "TriangleColors";
    case SectionKind::TriangleUvSet1: return "TriangleUvSet1";
    case SectionKind::TraceBvhNodes: return "TraceBvhNodes";
    case SectionKind::Instances: return "Instances";
    case SectionKind::Blas: return "Blas";
    }
    return "unknown(" + std::to_string(kind) + ")";
}

MappedFile::~MappedFile() { reset(); }

MappedFile::MappedFile(MappedFile&& other) noexcept : data_(other.data_), size_(other.size_) {
    other.data_ = nullptr;
    other.size_ = 0;
}

MappedFile& MappedFile::operator=(MappedFile&& other) noexcept {
    if (this != &other) {
        reset();
        data_ = other.data_;
        size_ = other.size_;
        other.data_ = nullptr;
        other.size_ = 0;
    }
    return *this;
}

void MappedFile::reset() {
    if (data_ != nullptr && size_ > 0) ::munmap(const_cast<uint8_t*>(data_), size_);
    data_ = nullptr;
    size_ = 0;
}

Status MappedFile::open(const std::string& path, MappedFile& out) {
    out.reset();
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return Status::error(path + ": cannot open: " + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        const int err = errno;
        ::close(fd);
        return Status::error(path + ": cannot stat: " + std::strerror(err));
    }
    if (!S_ISREG(st.st_mode)) {
        ::close(fd);
        return Status::error(path + ": not a regular file");
    }
    const auto size = static_cast<size_t>(st.st_size);
    if (size == 0) {
        ::close(fd);
        return Status::success(); // empty mapping; validation reports the truncation
    }
    void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    const int err = errno;
    ::close(fd);
    if (p == MAP_FAILED) return Status::error(path + ": cannot map: " + std::strerror(err));
    out.data_ = static_cast<const uint8_t*>(p);
    out.size_ = size;
    return Status::success();
}

Status KilnFile::open(const std::string& path, KilnFile& out) {
    out = KilnFile{};
    KILN_TRY(MappedFile::open(path, out.mapping_));
    out.bytes_ = out.mapping_.bytes();
    return out.load(path);
}

Status KilnFile::from_bytes(std::vector<uint8_t> bytes, const std::string& name, KilnFile& out) {
    out = KilnFile{};
    out.owned_ = std::move(bytes);
    out.bytes_ = out.owned_;
    return out.load(name);
}

Status KilnFile::load(const std::string& name) {
    path_ = name;
    KILN_TRY(validate_layout(bytes_, name));
    const FileHeader& h = header();
    table_ = {reinterpret_cast<const SectionEntry*>(bytes_.data() + h.section_table_offset), h.section_count};
    views_.assign(table_.size(), {});
    for (size_t i = 0; i < table_.size(); ++i) {
        const SectionEntry& e = table_[i];
        // An optional section of a kind this reader does not know was skipped by validate_layout
        // (its placement is unchecked): never form a view of it, never decompress it.
        if (!is_known_section_kind(e.kind)) continue;
        const std::span<const uint8_t> stored(bytes_.data() + e.offset, e.stored_size);
        if (e.compression == static_cast<uint32_t>(Compression::None)) {
            views_[i] = stored;
            continue;
        }
        if (e.compression != static_cast<uint32_t>(Compression::Zstd)) continue; // skipped kind
        const std::string label = name + ": section " + std::to_string(i) + " (" + section_kind_name(e.kind) + ")";
        const unsigned long long frame = ZSTD_getFrameContentSize(stored.data(), stored.size());
        if (frame == ZSTD_CONTENTSIZE_ERROR || frame == ZSTD_CONTENTSIZE_UNKNOWN || frame != e.uncompressed_size) {
            return Status::error(label + ": zstd frame size does not match uncompressed_size");
        }
        std::unique_ptr<uint8_t[]> buffer(new (std::nothrow) uint8_t[e.uncompressed_size == 0 ? 1 : e.uncompressed_size]);
        if (!buffer) return Status::error(label + ": cannot allocate " + std::to_string(e.uncompressed_size) + " bytes");
        const size_t n = ZSTD_decompress(buffer.get(), e.uncompressed_size, stored.data(), stored.size());
        if (ZSTD_isError(n) || n != e.uncompressed_size) {
            return Status::error(label + ": zstd decompression failed" +
                                 (ZSTD_isError(n) ? std::string(": ") + ZSTD_getErrorName(n) : std::string()));
        }
        views_[i] = {buffer.get(), e.uncompressed_size};
        decompressed_.push_back(std::move(buffer));
    }
    SectionViews views{table_, views_};
    return validate_contents(views, name);
}

const SectionEntry* KilnFile::find(SectionKind kind) const {
    for (const SectionEntry& e : table_) {
        if (e.kind == static_cast<uint32_t>(kind)) return &e;
    }
    return nullptr;
}

std::span<const uint8_t> KilnFile::section_bytes(SectionKind kind) const {
    for (size_t i = 0; i < table_.size(); ++i) {
        if (table_[i].kind == static_cast<uint32_t>(kind)) return views_[i];
    }
    return {};
}

const char* KilnFile::string(uint32_t id) const {
    const std::span<const uint8_t> s = section_bytes(SectionKind::StringTable);
    if (id == kNone || id >= s.size()) return "";
    return reinterpret_cast<const char*>(s.data() + id);
}

} // namespace kiln::format
