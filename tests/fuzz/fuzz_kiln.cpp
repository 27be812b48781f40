/// \file
/// Fuzz target: the .kiln reader and validator on arbitrary bytes, then a tiny CPU render of
/// whatever validates (the renderer trusts validated files, so this checks that trust).
///
/// Almost every mutation breaks an xxHash64 checksum, which would stop the fuzzer at the first
/// check. So each input runs twice: as given (the checksum checks themselves), then with every
/// checksum that can be located recomputed, so mutations reach the structural and content checks.

#include "format/checksum.h"
#include "format/kiln_format.h"
#include "tests/fuzz/fuzz_support.h"

#include <cstddef>
#include <cstring>
#include <vector>

namespace {

using namespace kiln::format;

/// Rewrites the section, table and header checksums of `b` where their ranges lie in the buffer.
void fix_checksums(std::vector<uint8_t>& b) {
    if (b.size() < sizeof(FileHeader)) return;
    FileHeader h;
    std::memcpy(&h, b.data(), sizeof(h));
    const uint64_t table_bytes = uint64_t{h.section_count} * sizeof(SectionEntry);
    if (h.section_entry_size == sizeof(SectionEntry) && h.section_count <= 4096 &&
        h.section_table_offset <= b.size() && table_bytes <= b.size() - h.section_table_offset) {
        for (uint32_t i = 0; i < h.section_count; ++i) {
            uint8_t* row = b.data() + h.section_table_offset + i * sizeof(SectionEntry);
            SectionEntry e;
            std::memcpy(&e, row, sizeof(e));
            if (e.offset <= b.size() && e.stored_size <= b.size() - e.offset) {
                e.checksum = xxhash64(b.data() + e.offset, e.stored_size);
                std::memcpy(row, &e, sizeof(e));
            }
        }
        h.section_table_checksum = xxhash64(b.data() + h.section_table_offset, table_bytes);
    }
    std::memcpy(b.data(), &h, sizeof(h));
    h.header_checksum = xxhash64(b.data(), offsetof(FileHeader, header_checksum));
    std::memcpy(b.data(), &h, sizeof(h));
}

void run(std::vector<uint8_t> bytes) {
    KilnFile file;
    if (!KilnFile::from_bytes(std::move(bytes), "fuzz.kiln", file).ok()) return;
    kiln::fuzz::render_tiny(file);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::vector<uint8_t> bytes(data, data + size);
    run(bytes);
    fix_checksums(bytes);
    run(std::move(bytes));
    return 0;
}
