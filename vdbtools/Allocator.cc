// The metamer command allocates with jemalloc (linked in vdbtools/CMakeLists.txt, Debian's
// libjemalloc), told here to back its memory with transparent huge pages.
//
// Debian's kernels leave THP at "madvise": a process gets 2 MiB pages only where it asks, and
// glibc's malloc asks nowhere. Every stage touches most of its memory once, right after
// allocating it — the payload table, the column lists, the planes, and the millions of small
// OpenVDB leaves of voxelize and of a volume.vdb — so with 4 KiB pages much of the time went to
// page faults: on the development machine, a virtual machine, a first touch costs about
// 2.6 ms per MB in 4 KiB pages and 1.8 ms in 2 MiB ones (0.07 ms where the guest already holds
// the memory). jemalloc's thp:always covers small blocks too, which a hint on large blocks
// alone (what this file did before) could not. The MALLOC_CONF environment variable still
// overrides this (jemalloc reads it after the string below).
extern "C" {
// Read by jemalloc when it starts; the executable's definition takes the library's place.
const char* malloc_conf = "thp:always,metadata_thp:auto";
}

// Sized deallocation goes through the size-blind free(). jemalloc's sized operator delete
// (sdallocx) trusts the size it is given to find the block's size class, and a library that
// passes the wrong one corrupts the heap: OpenImageIO 2.4's TextureSystem::destroy deletes its
// 184-byte implementation through the 1-byte interface type, and `metamer print` on a mesh
// with five textures (textured/spider in the shared meshes) then crashed later, at random, in
// unrelated code. free() looks the size up itself. The executable's definitions take the
// place of jemalloc's for every library (the unsized ones too, so that every plain delete is the
// same free).
#include <cstdlib>
#include <new>

void operator delete(void* p) noexcept {
    std::free(p);
}
void operator delete[](void* p) noexcept {
    std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
    std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
    std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
    std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
    std::free(p);
}
