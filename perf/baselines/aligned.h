// 64-byte aligned std::vector for benchmark buffers: a 512-bit load that straddles two cache lines
// costs two, and glibc's large allocations are only 16-byte aligned, which would measure the
// allocator instead of the kernel. The library's own arenas are 64-byte aligned too.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>
#include <vector>

namespace hsac::perf {

template <class T>
struct AlignedAllocator {
    using value_type = T;
    static constexpr std::size_t kAlign = 64;
    AlignedAllocator() = default;

    template <class U>
    AlignedAllocator(const AlignedAllocator<U>&) {}

    T* allocate(std::size_t n) {
        const std::size_t bytes = (n * sizeof(T) + kAlign - 1) / kAlign * kAlign;
        void* p = std::aligned_alloc(kAlign, bytes);
        if (!p) throw std::bad_alloc();
        return static_cast<T*>(p);
    }

    void deallocate(T* p, std::size_t) { std::free(p); }

    template <class U>
    bool operator==(const AlignedAllocator<U>&) const {
        return true;
    }
};

template <class T>
using AlignedVec = std::vector<T, AlignedAllocator<T>>;

}  // namespace hsac::perf
