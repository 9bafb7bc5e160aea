// Commands whose work is a separate program built beside the keepout executable: the benchmarks
// (they link Google Benchmark, PCL and VTK), replay (it links ROS 1's rosbag) and interactive
// (keepout-desk links GLFW, OpenGL and Dear ImGui). The keepout
// command itself links neither, so it builds and runs on a machine without them.

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/commands.h"

#include "keepout/common/error.h"

namespace keepout::apps {
namespace {

/// Replaces this process by `name`, from this executable's folder, with `args`.
/// @throws InputError (with `missing`, which says how to get it) when the program is not there.
[[noreturn]] void ExecSibling(const std::string& name, const std::vector<std::string>& args,
                              const std::string& missing) {
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe");
  const std::filesystem::path program = self.parent_path() / name;
  if (!std::filesystem::exists(program)) {
    throw InputError(program.string() + " is missing: " + missing);
  }
  std::vector<std::string> storage{program.string()};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  argv.reserve(storage.size() + 1);
  for (std::string& arg : storage) argv.push_back(arg.data());
  argv.push_back(nullptr);
  std::fflush(stdout);
  ::execv(program.c_str(), argv.data());
  throw InputError("cannot run " + program.string() + ": " + std::strerror(errno));
}

}  // namespace

int RunBench(const std::string& name, const std::vector<std::string>& args) {
  ExecSibling("keepout-bench-" + name, args,
              "`make bench` installs the benchmark's baseline libraries and builds it");
}

int RunInteractive(const std::vector<std::string>& args) {
  ExecSibling("keepout-desk", args,
              "the desk's window needs GLFW, OpenGL and Dear ImGui: run scripts/install-deps.sh "
              "dev (it installs libglfw3-dev, libgl-dev and libimgui-dev), then configure again "
              "and rebuild");
}

int RunReplay(const ReplayCommandOptions& options) {
  std::vector<std::string> args{"--bag", options.bag_path, "--out", options.out_csv};
  if (!options.config_path.empty()) {
    args.insert(args.end(), {"--config", options.config_path});
  }
  ExecSibling("keepout-replay", args,
              "replay reads a bag with ROS 1's rosbag, and this keepout was built without ROS 1: "
              "run scripts/install-deps.sh (it installs ROS 1), then configure again with "
              "-DKEEPOUT_ROS=ON and rebuild");
}

}  // namespace keepout::apps
