#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>

#include <sys/mman.h>

namespace keepout {

namespace huge_page_internal {
/// The bytes a huge block of `bytes` occupies: a whole number of 2 MiB pages, rounded up to a
/// size class (1, 1.25, 1.5 or 1.75 times a power of two, so at most a quarter more), so that a
/// freed block fits the next request of about its size. Untouched pages of the rounding are never
/// faulted in.
std::size_t BlockBytes(std::size_t bytes) noexcept;
/// A freed block of at least `block_bytes` (a BlockBytes() value) and at most twice that from the
/// cache, or null.
void* TakeCachedBlock(std::size_t block_bytes) noexcept;
/// Keeps a block for the next TakeCachedBlock() of its size, or frees it when the cache holds
/// kMostCachedBytes already.
void RecycleBlock(void* p, std::size_t block_bytes) noexcept;
/// The bytes the cache may hold: about five step-1 keep-out solids' worth (building one at
/// 640x480, 246,340 triangles, and freeing it leaves 100 MiB of blocks).
inline constexpr std::size_t kMostCachedBytes = std::size_t{512} << 20;
/// The bytes it holds now (for tests).
std::size_t CachedBytes() noexcept;
}  // namespace huge_page_internal

/// A std::allocator for the large read-only arrays that the haptic thread searches (a mesh
/// index's nodes and triangles: tens of megabytes, read at random). Blocks of 2 MiB or more are
/// aligned to 2 MiB and marked MADV_HUGEPAGE, so that where the kernel has transparent huge pages
/// (`enabled` set to `madvise` or `always`) the search walks 2 MiB pages: a 4 KiB page per node
/// visited costs a TLB miss each once the array outgrows the TLB's reach (about 8 MB). Where the
/// kernel declines, the memory is ordinary pages: nothing else changes. Smaller blocks come from
/// operator new as usual.
///
/// Freed huge blocks are kept (up to 512 MiB in all) and handed to the next request of their size
/// class, or of a class at least half theirs: a keep-out solid rebuilt for each drawn area reuses
/// the last one's pages, which the kernel would otherwise zero afresh (a sixth of the build's time
/// at pixel step 1). The haptic thread never allocates or frees (HapticLoop hands volumes back to
/// SetVolume's caller), so the cache's lock is never taken there. Under AddressSanitizer nothing is
/// kept, so that a use after free stays detectable.
template <typename T>
class HugePageAllocator {
 public:
  using value_type = T;
  static constexpr std::size_t kHugePage = std::size_t{2} << 20;
  static constexpr std::size_t kLargestBlock = std::size_t{1} << 62;

  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}  // NOLINT(google-explicit-constructor)

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    // No memory is that large, and rounding it up to whole huge pages would wrap.
    if (bytes > kLargestBlock) throw std::bad_alloc();
    if (bytes < kHugePage)
      return static_cast<T*>(::operator new (bytes, std::align_val_t{alignof(T)}));
    const std::size_t block = huge_page_internal::BlockBytes(bytes);
    if (void* cached = huge_page_internal::TakeCachedBlock(block)) return static_cast<T*>(cached);
    void* p = std::aligned_alloc(kHugePage, block);
    if (p == nullptr) throw std::bad_alloc();
    // Advice only: an error (a kernel without THP) leaves ordinary pages.
    static_cast<void>(::madvise(p, block, MADV_HUGEPAGE));
    return static_cast<T*>(p);
  }

  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) < kHugePage) {
      ::operator delete (p, std::align_val_t{alignof(T)});
    } else {
      huge_page_internal::RecycleBlock(p, huge_page_internal::BlockBytes(n * sizeof(T)));
    }
  }

  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }
};

}  // namespace keepout
