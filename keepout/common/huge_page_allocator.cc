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
  // Blocks handed out for a smaller class than their own, with their own size, so that freeing
  // one recycles all of it.
  std::array<Block, 64> lent{};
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
  // The smallest block of at least the class, and at most twice it (a larger one is left for a
  // larger request); one of another class only while its size can be remembered.
  Cache::Block* best = nullptr;
  for (Cache::Block& b : cache.blocks) {
    if (b.p != nullptr && b.bytes >= block_bytes && b.bytes <= 2 * block_bytes &&
        (best == nullptr || b.bytes < best->bytes)) {
      best = &b;
    }
  }
  if (best == nullptr) return nullptr;
  if (best->bytes != block_bytes) {
    Cache::Block* slot = nullptr;
    for (Cache::Block& l : cache.lent) {
      if (l.p == nullptr) {
        slot = &l;
        break;
      }
    }
    if (slot == nullptr) return nullptr;
    *slot = *best;
  }
  void* p = best->p;
  cache.bytes -= best->bytes;
  *best = {};
  return p;
}

void RecycleBlock(void* p, std::size_t block_bytes) noexcept {
  if (p == nullptr) return;
#if defined(__SANITIZE_ADDRESS__)
  static_cast<void>(block_bytes);  // nothing is kept: every block is freed
#else
  {
    Cache& cache = TheCache();
    const std::lock_guard<std::mutex> lock(cache.mutex);
    for (Cache::Block& l : cache.lent) {
      if (l.p == p) {
        block_bytes = l.bytes;  // lent for a smaller class: it is this large
        l = {};
        break;
      }
    }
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
