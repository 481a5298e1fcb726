// Large C++ allocations of the metamer command ask for transparent huge pages.
//
// Debian's kernels leave THP at "madvise": a process gets 2 MiB pages only where it asks. The
// print path touches each of its large buffers (payload table, column lists, slices, planes)
// once right after allocating it, so with 4 KiB pages a good part of voxelize and of the
// surface pass went to page faults (17 % of metamer print's samples on the development
// machine, a virtual machine where each fault is dear). Replacing the global operator new here,
// in the executable only, covers every std::vector and OpenVDB buffer of the print path; blocks
// stay malloc'ed and free'd, so every operator delete (ours or the library's) matches.
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <new>

namespace {

constexpr size_t kHugePage = size_t(2) << 20;

void* allocate(size_t n) {
    void* p = std::malloc(n ? n : 1);
    if (!p) throw std::bad_alloc();
    if (n >= 2 * kHugePage) {
        // The whole 2 MiB pages inside the block; a hint only (ignored where THP is off).
        const uintptr_t b = (uintptr_t(p) + kHugePage - 1) & ~(kHugePage - 1);
        const uintptr_t e = (uintptr_t(p) + n) & ~(kHugePage - 1);
        if (e > b) madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);
    }
    return p;
}

} // namespace

void* operator new(size_t n) { return allocate(n); }
void* operator new[](size_t n) { return allocate(n); }
void* operator new(size_t n, const std::nothrow_t&) noexcept {
    try {
        return allocate(n);
    } catch (...) {
        return nullptr;
    }
}
void* operator new[](size_t n, const std::nothrow_t&) noexcept {
    try {
        return allocate(n);
    } catch (...) {
        return nullptr;
    }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
