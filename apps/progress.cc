#include "apps/progress.h"

#include <unistd.h>

#include <cstdio>

namespace keepout::apps {

void Progress(const std::string& label, std::size_t done, std::size_t total) {
  // A log (not a terminal) gets a line at every tenth, not a redrawn bar.
  if (!isatty(fileno(stderr))) {
    if (total == 0 || (10 * done / total != 10 * (done - 1) / total) || done == total) {
      std::fprintf(stderr, "%s %zu/%zu\n", label.c_str(), done, total);
    }
    return;
  }
  constexpr int kWidth = 30;
  const int filled = total ? static_cast<int>(kWidth * done / total) : kWidth;
  std::fprintf(stderr, "\r%s [%s%s] %zu/%zu", label.c_str(),
               std::string(static_cast<std::size_t>(filled), '#').c_str(),
               std::string(static_cast<std::size_t>(kWidth - filled), '.').c_str(), done, total);
  if (done == total) std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

}  // namespace keepout::apps
