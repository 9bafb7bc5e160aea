// keepout replay --bag FILE.bag [--config C.yaml] --out F.csv

#include <cstdio>

#include <unistd.h>

#include "apps/commands.h"

#include "keepout/common/error.h"
#ifdef KEEPOUT_HAVE_ROS
#include "ros/replay.h"
#endif

namespace keepout::apps {

int RunReplay(const ReplayCommandOptions& options) {
#ifdef KEEPOUT_HAVE_ROS
  // Progress is for a person at a terminal, and it starts only once the bag and the config have
  // been read: an input error stays the one line on stderr that the CLI contract promises (the
  // "replaying" line used to come first). A failure halfway ends the progress line first.
  const bool terminal = isatty(STDERR_FILENO) == 1;
  bool started = false, open_line = false;
  ros_node::ReplaySummary summary;
  try {
    summary = ros_node::ReplayBag(
        {options.bag_path, options.config_path, options.out_csv}, [&](double fraction) {
          if (!terminal) return;
          if (!started) std::fprintf(stderr, "replaying %s\n", options.bag_path.c_str());
          started = true;
          open_line = fraction < 1;
          std::fprintf(stderr, "\r  %3.0f %%%s", 100 * fraction, open_line ? "" : "\n");
        });
  } catch (...) {
    if (open_line) std::fprintf(stderr, "\n");
    throw;
  }
  std::printf("replayed  %zu messages, %.2f s of session, %zu ticks\n", summary.messages,
              summary.duration_s, summary.ticks);
  std::printf("areas     %zu armed; peak force %.3f N\n", summary.areas_armed,
              summary.peak_force_N);
  std::printf("wrote     %s\n", options.out_csv.c_str());
  return 0;
#else
  (void)options;
  throw InputError(
      "this keepout was built without ROS 1, which replay needs to read a bag: run "
      "scripts/install-deps.sh (it installs ROS 1) and rebuild");
#endif
}

}  // namespace keepout::apps
