#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>

#include <sys/mman.h>

namespace keepout {

/// A std::allocator for the large read-only arrays that the haptic thread searches (a mesh
/// index's nodes and triangles: tens of megabytes, read at random). Blocks of 2 MiB or more are
/// aligned to 2 MiB and marked MADV_HUGEPAGE, so that where the kernel has transparent huge pages
/// (`enabled` set to `madvise` or `always`) the search walks 2 MiB pages: a 4 KiB page per node
/// visited costs a TLB miss each once the array outgrows the TLB's reach (about 8 MB). Where the
/// kernel declines, the memory is ordinary pages: nothing else changes. Smaller blocks come from
/// operator new as usual.
template <typename T>
class HugePageAllocator {
 public:
  using value_type = T;
  static constexpr std::size_t kHugePage = std::size_t{2} << 20;

  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}  // NOLINT(google-explicit-constructor)

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kHugePage) return static_cast<T*>(::operator new(bytes, std::align_val_t{alignof(T)}));
    const std::size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
    void* p = std::aligned_alloc(kHugePage, rounded);
    if (p == nullptr) throw std::bad_alloc();
    // Advice only: an error (a kernel without THP) leaves ordinary pages.
    static_cast<void>(::madvise(p, rounded, MADV_HUGEPAGE));
    return static_cast<T*>(p);
  }

  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) < kHugePage) {
      ::operator delete(p, std::align_val_t{alignof(T)});
    } else {
      std::free(p);
    }
  }

  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }
};

}  // namespace keepout
