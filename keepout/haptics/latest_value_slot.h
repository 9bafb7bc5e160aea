#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "keepout/common/contract.h"

namespace keepout {

/// Hands the latest value of a small trivially copyable type from one writer thread (a ROS
/// callback) to readers (the haptic loop) without locks or allocation.
///
/// A sequence lock whose payload lives in atomic words (release stores, acquire loads; after
/// Boehm, "Can seqlocks get along with programming language memory models?"), so there is no data
/// race for the compiler or for ThreadSanitizer, and no standalone fence (which GCC's TSan cannot
/// check). A reader never blocks the writer; it retries a bounded number of times if
/// it caught a write half-way, and then reports failure instead of spinning.
template <typename T>
class LatestValueSlot {
  static_assert(std::is_trivially_copyable_v<T>, "the slot copies T as raw words");
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;

 public:
  /// One writer only.
  void Write(const T& value) noexcept {
    std::array<std::uint64_t, kWords> words{};
    std::memcpy(words.data(), &value, sizeof(T));
    const std::uint64_t seq = sequence_.load(std::memory_order_relaxed);
    KEEPOUT_DASSERT((seq & 1) == 0);  // odd here: a second writer is half-way through
    sequence_.store(seq + 1, std::memory_order_relaxed);  // odd: a write is under way
    // Release stores: a reader that sees any new word also sees the odd sequence before it.
    for (std::size_t i = 0; i < kWords; ++i) words_[i].store(words[i], std::memory_order_release);
    sequence_.store(seq + 2, std::memory_order_release);
  }

  /// Copies the latest value into *out. False if nothing was ever written, or if every one of
  /// `max_attempts` tries overlapped a write (then *out is unchanged).
  bool Read(T* out, int max_attempts = 16) const noexcept {
    for (int attempt = 0; attempt < max_attempts; ++attempt) {
      const std::uint64_t before = sequence_.load(std::memory_order_acquire);
      if (before == 0) return false;
      if (before & 1) continue;
      std::array<std::uint64_t, kWords> words;
      // Acquire loads: the sequence check below cannot move before them.
      for (std::size_t i = 0; i < kWords; ++i) words[i] = words_[i].load(std::memory_order_acquire);
      if (sequence_.load(std::memory_order_relaxed) == before) {
        std::memcpy(static_cast<void*>(out), words.data(), sizeof(T));  // T is trivially copyable
        return true;
      }
    }
    return false;
  }

  /// How many values were written so far.
  std::uint64_t writes() const noexcept { return sequence_.load(std::memory_order_acquire) / 2; }

 private:
  std::atomic<std::uint64_t> sequence_{0};
  std::array<std::atomic<std::uint64_t>, kWords> words_{};
};

}  // namespace keepout
