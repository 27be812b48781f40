/// kiln-compile's operator new (compiler/huge_page_heap.cpp), linked into this test as into the
/// executable: large blocks are their own 2 MiB-aligned mappings and go away on delete, small ones
/// still come from malloc, and containers that grow through both keep their contents.

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdint>
#include <memory>
#include <new>
#include <numeric>
#include <vector>

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

namespace {

constexpr size_t kHugePage = size_t{2} << 20;

/// Whether the page at `address` is mapped in this process (mincore fails with ENOMEM where not).
bool mapped(uintptr_t address) {
    unsigned char resident = 0;
    return ::mincore(reinterpret_cast<void*>(address), static_cast<size_t>(::sysconf(_SC_PAGESIZE)), &resident) == 0 ||
           errno != ENOMEM;
}

TEST(HugePageHeap, LargeBlocksAreAlignedMappingsUnmappedOnDelete) {
    for (const size_t bytes : {size_t{1} << 20, size_t{4} << 20, (size_t{9} << 20) + 123}) {
        auto* p = new uint8_t[bytes];
        volatile uintptr_t address = reinterpret_cast<uintptr_t>(p); // volatile: no use-after-free warning on the probe
        ASSERT_EQ(address % kHugePage, 0u) << bytes;
        p[0] = 1;
        p[bytes - 1] = 2; // the whole block is writable
        EXPECT_EQ(p[0] + p[bytes - 1], 3);
        EXPECT_TRUE(mapped(address));
        delete[] p;
        EXPECT_FALSE(mapped(address)) << "a large block's mapping is gone after delete";
    }
}

TEST(HugePageHeap, SmallBlocksComeFromMalloc) {
    auto* p = new char[1000];
    EXPECT_GE(::malloc_usable_size(p), 1000u); // only meaningful for a malloc block
    delete[] p;
    auto* zero = ::operator new(0);
    EXPECT_NE(zero, nullptr);
    ::operator delete(zero);
}

TEST(HugePageHeap, GrowingVectorKeepsItsContents) {
    std::vector<uint32_t> v;
    for (uint32_t i = 0; i < (8u << 20) / sizeof(uint32_t); ++i) v.push_back(i); // through malloc, then mappings
    uint64_t expected = 0;
    for (uint64_t i = 0; i < v.size(); ++i) expected += i;
    EXPECT_EQ(std::accumulate(v.begin(), v.end(), uint64_t{0}), expected);
    std::vector<std::unique_ptr<std::vector<uint8_t>>> many;
    for (int i = 0; i < 16; ++i) many.push_back(std::make_unique<std::vector<uint8_t>>(size_t{5} << 20, uint8_t(i)));
    for (int i = 0; i < 16; i += 2) many[i].reset(); // freed out of order
    for (int i = 1; i < 16; i += 2) EXPECT_EQ((*many[i])[12345], uint8_t(i));
}

TEST(HugePageHeap, ImpossibleSizesFailAsTheStandardSays) {
    volatile size_t impossible = SIZE_MAX - 4096; // not a constant: no compile-time size warning
    EXPECT_EQ(::operator new(impossible, std::nothrow), nullptr);
    EXPECT_THROW(static_cast<void>(::operator new(impossible)), std::bad_alloc);
}

} // namespace
