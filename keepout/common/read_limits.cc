#include "keepout/common/read_limits.h"

#include <atomic>

#include "keepout/common/error.h"

namespace keepout {
namespace {

std::atomic<std::size_t> g_max_points{ReadLimits{}.max_points};
std::atomic<std::size_t> g_max_faces{ReadLimits{}.max_faces};

void Check(std::size_t count, std::size_t limit, const std::string& field, const char* what,
           const char* option) {
  if (count <= limit) return;
  throw InputError(field + " declares " + std::to_string(count) + " " + what +
                   "; keepout reads at most " + std::to_string(limit) + " (" + option +
                   " raises the limit)");
}

}  // namespace

ReadLimits GetReadLimits() {
  return {g_max_points.load(std::memory_order_relaxed), g_max_faces.load(std::memory_order_relaxed)};
}

void SetReadLimits(const ReadLimits& limits) {
  g_max_points.store(limits.max_points, std::memory_order_relaxed);
  g_max_faces.store(limits.max_faces, std::memory_order_relaxed);
}

void CheckPointCount(std::size_t count, const std::string& field) {
  Check(count, g_max_points.load(std::memory_order_relaxed), field, "points", "--max-points");
}

void CheckFaceCount(std::size_t count, const std::string& field) {
  Check(count, g_max_faces.load(std::memory_order_relaxed), field, "faces", "--max-faces");
}

}  // namespace keepout
