/// \file
/// kiln-compile's global operator new and delete: a block of kHugeBlockBytes or more is its own
/// anonymous mapping, 2 MiB aligned and advised MADV_HUGEPAGE, so the large arrays a compile
/// fills once (triangle rows, tree nodes, cache payloads parsed out) fault in 2 MiB pages rather
/// than 4 KiB ones. On a warm dragons7m compile 4 KiB faults were over 40 % of the CPU time
/// (33 000 faults for ~130 MB of fresh arrays; bench/results/2026-12-21-compile-cache.md);
/// glibc's own switch for this (GLIBC_TUNABLES=glibc.malloc.hugetlb=1) is read only at process
/// start. Smaller blocks, and every block when a mapping fails, go to malloc as before. Linked
/// into the kiln-compile executable only: a library must not replace its host's allocator.
///
/// The mappings are kept in a fixed table (no allocation inside operator new); delete looks a
/// pointer up there only when it is 2 MiB aligned, which a malloc pointer almost never is, and
/// frees anything it does not find.

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <mutex>
#include <new>

#include <sys/mman.h>

namespace {

constexpr size_t kHugePage = size_t{2} << 20;
/// Below this, malloc's 4 KiB pages cost little. 1 MiB since 2026-12-22 (4 MiB before): a warm
/// dragons7m compile read its PLY parse back into 1.6 and 3.2 MB arrays, 1 200 faults of 4 KiB
/// pages, about 10 ms on the VM (parse + import 0.023 -> 0.010 s); a block just over 1 MiB takes
/// up to twice its size once touched, and peak RSS did not change on the bench scenes.
constexpr size_t kHugeBlockBytes = size_t{1} << 20;
constexpr size_t kMaxHugeBlocks = 4096;             ///< live large blocks; more go to malloc

struct HugeBlock {
    void* start;
    size_t bytes;
};

std::mutex huge_mutex;
HugeBlock huge_blocks[kMaxHugeBlocks];
size_t huge_count = 0;

size_t round_up(size_t v, size_t a) { return (v + a - 1) / a * a; }

bool remember(void* start, size_t bytes) {
    std::lock_guard lock(huge_mutex);
    if (huge_count == kMaxHugeBlocks) return false;
    huge_blocks[huge_count++] = {start, bytes};
    return true;
}

/// The bytes of the large block at `p`, forgotten, or 0 when `p` is not one.
size_t forget(void* p) {
    std::lock_guard lock(huge_mutex);
    for (size_t i = 0; i < huge_count; ++i) {
        if (huge_blocks[i].start != p) continue;
        const size_t bytes = huge_blocks[i].bytes;
        huge_blocks[i] = huge_blocks[--huge_count];
        return bytes;
    }
    return 0;
}

/// A 2 MiB-aligned mapping of at least `n` bytes advised for huge pages, or null.
void* map_huge(size_t n) {
    if (n > SIZE_MAX / 2) return nullptr;
    const size_t bytes = round_up(n, kHugePage);
    const size_t reserved = bytes + kHugePage; // room to align the start
    void* m = ::mmap(nullptr, reserved, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (m == MAP_FAILED) return nullptr;
    const auto base = reinterpret_cast<uintptr_t>(m);
    const uintptr_t start = round_up(base, kHugePage);
    if (start > base) ::munmap(m, start - base);
    const uintptr_t end = base + reserved;
    if (end > start + bytes) ::munmap(reinterpret_cast<void*>(start + bytes), end - (start + bytes));
    void* p = reinterpret_cast<void*>(start);
    ::madvise(p, bytes, MADV_HUGEPAGE); // advice only: without it the block still works
    if (!remember(p, bytes)) {
        ::munmap(p, bytes);
        return nullptr;
    }
    return p;
}

void* allocate(size_t n) noexcept {
    if (n >= kHugeBlockBytes) {
        if (void* p = map_huge(n)) return p;
    }
    return std::malloc(n == 0 ? 1 : n);
}

void* allocate_or_throw(size_t n) {
    for (;;) {
        if (void* p = allocate(n)) return p;
        const std::new_handler handler = std::get_new_handler();
        if (handler == nullptr) throw std::bad_alloc();
        handler();
    }
}

void release(void* p) noexcept {
    if (p == nullptr) return;
    if (reinterpret_cast<uintptr_t>(p) % kHugePage == 0) {
        if (const size_t bytes = forget(p)) {
            ::munmap(p, bytes);
            return;
        }
    }
    std::free(p);
}

} // namespace

void* operator new(size_t n) { return allocate_or_throw(n); }
void* operator new[](size_t n) { return allocate_or_throw(n); }
void* operator new(size_t n, const std::nothrow_t&) noexcept {
    try {
        return allocate_or_throw(n);
    } catch (const std::bad_alloc&) {
        return nullptr;
    }
}
void* operator new[](size_t n, const std::nothrow_t& tag) noexcept { return operator new(n, tag); }
void operator delete(void* p) noexcept { release(p); }
void operator delete[](void* p) noexcept { release(p); }
void operator delete(void* p, size_t) noexcept { release(p); }
void operator delete[](void* p, size_t) noexcept { release(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { release(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { release(p); }
