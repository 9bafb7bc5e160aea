#pragma once

// How much a reader takes from a file's header before refusing it. Every reader already checks a
// declared count against the bytes that are there; these limits also refuse a file that really
// is that large, with a clear error rather than gigabytes read and reserved. The defaults are far
// above any endoscope (a 4K stereo cloud has 8.3 M points) and `keepout --max-points`,
// `--max-faces` raise them.

#include <cstddef>
#include <cstdint>
#include <string>

namespace keepout {

struct ReadLimits {
  std::size_t max_points = 50'000'000;  ///< cloud points, mesh vertices
  std::size_t max_faces = 100'000'000;  ///< mesh triangles (a polygon counts as one face)

  /// No limit: only the checks against the bytes present remain.
  static ReadLimits None() { return {SIZE_MAX, SIZE_MAX}; }
};

/// The limits every reader applies (process-wide, thread-safe; set once at start).
ReadLimits GetReadLimits();
void SetReadLimits(const ReadLimits& limits);

/// Sets the limits for its lifetime and then restores the ones before it (tests; a caller that
/// reads one known large file). Not for concurrent use with other readers' settings.
class ScopedReadLimits {
 public:
  explicit ScopedReadLimits(const ReadLimits& limits) : saved_(GetReadLimits()) {
    SetReadLimits(limits);
  }
  ~ScopedReadLimits() { SetReadLimits(saved_); }
  ScopedReadLimits(const ScopedReadLimits&) = delete;
  ScopedReadLimits& operator=(const ScopedReadLimits&) = delete;

 private:
  ReadLimits saved_;
};

/// @throws InputError "FIELD declares COUNT points; keepout reads at most LIMIT (--max-points
///         raises the limit)" when `count` is above the points limit.
void CheckPointCount(std::size_t count, const std::string& field);
/// The same for faces (--max-faces).
void CheckFaceCount(std::size_t count, const std::string& field);

}  // namespace keepout
