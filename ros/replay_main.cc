// keepout-replay --bag FILE.bag [--config C.yaml] --out F.csv
//
// The ROS half of `keepout replay`: the keepout command (which links no ROS) parses the options
// and runs this program, built beside it only where ROS 1 is installed. It reads the bag with
// rosbag and runs it through the node's own logic (replay.h). The same contract as every keepout
// command: one error line on stderr and exit 2 for bad input, 1 for an internal error.

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "keepout/common/error.h"
#include "ros/replay.h"

namespace {

constexpr const char* kCommand = "keepout replay";

int Usage(const std::string& problem) {
  std::fprintf(stderr, "%s: error: %s (usage: keepout replay --bag FILE.bag [--config C.yaml] --out F.csv)\n",
               kCommand, problem.c_str());
  return 2;
}

int Run(int argc, char** argv) {
  keepout::ros_node::ReplayOptions options;
  // `keepout replay` has validated the options already; this loop only maps them back.
  for (int i = 1; i < argc; i += 2) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) return Usage(flag + " needs a value");
    const std::string value = argv[i + 1];
    if (flag == "--bag") {
      options.bag_path = value;
    } else if (flag == "--config") {
      options.config_path = value;
    } else if (flag == "--out") {
      options.out_csv = value;
    } else {
      return Usage("unknown option " + flag);
    }
  }
  if (options.bag_path.empty() || options.out_csv.empty()) return Usage("--bag and --out are required");

  // Progress is for a person at a terminal, and it starts only once the bag and the config have
  // been read: an input error stays the one line on stderr that the CLI contract promises. A
  // failure halfway ends the progress line first.
  const bool terminal = isatty(STDERR_FILENO) == 1;
  bool started = false, open_line = false;
  keepout::ros_node::ReplaySummary summary;
  try {
    summary = keepout::ros_node::ReplayBag(options, [&](double fraction) {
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
  if (summary.late_messages > 0)
    std::fprintf(stderr,
                 "warning: the recorder fell behind: %zu arm messages arrived more than %.0f ms "
                 "after their stamps (up to %.0f ms); they were replayed at their stamps, but "
                 "record on the dVRK's PC or with fewer topics next time\n",
                 summary.late_messages, 1e3 * keepout::ros_node::kLateRecordS,
                 1e3 * summary.max_recorder_lag_s);
  if (summary.pairs_skipped > 0)
    std::fprintf(stderr,
                 "note: the config has %zu more master-tool pair%s (arms); this replay is of the "
                 "first, %s, alone\n",
                 summary.pairs_skipped, summary.pairs_skipped == 1 ? "" : "s",
                 summary.pair.c_str());
  std::printf("wrote     %s\n", options.out_csv.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const keepout::InputError& e) {
    std::string message = e.what();
    std::replace(message.begin(), message.end(), '\n', ' ');
    std::fprintf(stderr, "%s: error: %s\n", kCommand, message.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: internal error: %s\n", kCommand, e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: internal error\n", kCommand);
  }
  return 1;
}
