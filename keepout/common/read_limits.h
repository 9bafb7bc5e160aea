#pragma once

// How much a reader takes from a file's header before refusing it. Every reader already checks a
// declared count against the bytes that are there; these limits also refuse a file that really
// is that large, with a clear error rather than gigabytes read and reserved. The defaults are far
// above any endoscope (a 4K stereo cloud has 8.3 M points) and `keepout --max-points`,
// `--max-faces` raise them.

#include <cstddef>
#include <string>

namespace keepout {

struct ReadLimits {
  std::size_t max_points = 50'000'000;  ///< cloud points, mesh vertices
  std::size_t max_faces = 100'000'000;  ///< mesh triangles (a polygon counts as one face)
};

/// The limits every reader applies (process-wide, thread-safe; set once at start).
ReadLimits GetReadLimits();
void SetReadLimits(const ReadLimits& limits);

/// @throws InputError "FIELD declares COUNT points; keepout reads at most LIMIT (--max-points
///         raises the limit)" when `count` is above the points limit.
void CheckPointCount(std::size_t count, const std::string& field);
/// The same for faces (--max-faces).
void CheckFaceCount(std::size_t count, const std::string& field);

}  // namespace keepout
