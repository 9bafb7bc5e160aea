#include "keepout/common/huge_page_allocator.h"

#include <array>
#include <bit>
#include <cstdlib>
#include <mutex>

namespace keepout::huge_page_internal {
namespace {

constexpr std::size_t kPage = std::size_t{2} << 20;

struct Cache {
  struct Block {
    void* p = nullptr;
    std::size_t bytes = 0;
  };
  std::mutex mutex;
  std::array<Block, 64> blocks{};  // fixed: freeing a block never allocates
  std::size_t bytes = 0;
};

Cache& TheCache() {
  static Cache* cache = new Cache;  // never destroyed: blocks may be freed during static teardown
  return *cache;
}

}  // namespace

std::size_t BlockBytes(std::size_t bytes) noexcept {
  const std::size_t pages = (bytes + kPage - 1) / kPage;
  if (pages <= 4) return pages * kPage;
  // The class: the top three bits of the page count, rounded up.
  const int shift = static_cast<int>(std::bit_width(pages)) - 3;
  const std::size_t step = std::size_t{1} << shift;
  return (pages + step - 1) / step * step * kPage;
}

void* TakeCachedBlock(std::size_t block_bytes) noexcept {
  Cache& cache = TheCache();
  const std::lock_guard<std::mutex> lock(cache.mutex);
  for (Cache::Block& b : cache.blocks) {
    if (b.p != nullptr && b.bytes == block_bytes) {
      void* p = b.p;
      b = {};
      cache.bytes -= block_bytes;
      return p;
    }
  }
  return nullptr;
}

void RecycleBlock(void* p, std::size_t block_bytes) noexcept {
  if (p == nullptr) return;
#if !defined(__SANITIZE_ADDRESS__)
  {
    Cache& cache = TheCache();
    const std::lock_guard<std::mutex> lock(cache.mutex);
    if (cache.bytes + block_bytes <= kMostCachedBytes) {
      for (Cache::Block& b : cache.blocks) {
        if (b.p == nullptr) {
          b = {p, block_bytes};
          cache.bytes += block_bytes;
          return;
        }
      }
    }
  }
#endif
  std::free(p);
}

std::size_t CachedBytes() noexcept {
  Cache& cache = TheCache();
  const std::lock_guard<std::mutex> lock(cache.mutex);
  return cache.bytes;
}

}  // namespace keepout::huge_page_internal
