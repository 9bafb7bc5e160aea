// keepout replay --bag FILE.bag [--config C.yaml] --out F.csv

#include <cstdio>

#include "apps/commands.h"

#include "keepout/common/error.h"
#ifdef KEEPOUT_HAVE_ROS
#include "ros/replay.h"
#endif

namespace keepout::apps {

int RunReplay(const ReplayCommandOptions& options) {
#ifdef KEEPOUT_HAVE_ROS
  std::fprintf(stderr, "replaying %s\n", options.bag_path.c_str());
  const ros_node::ReplaySummary summary = ros_node::ReplayBag(
      {options.bag_path, options.config_path, options.out_csv}, [](double fraction) {
        std::fprintf(stderr, "\r  %3.0f %%", 100 * fraction);
        if (fraction >= 1) std::fprintf(stderr, "\n");
      });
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
