#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "apps/commands.h"

#include "keepout/common/error.h"

namespace keepout::apps {

int RunBench(const std::string& name, const std::vector<std::string>& args) {
  // The benchmarks are separate programs (they link Google Benchmark and, later, PCL and VTK);
  // they are built beside this executable.
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe");
  const std::filesystem::path program = self.parent_path() / ("keepout-bench-" + name);
  if (!std::filesystem::exists(program)) {
    throw InputError("benchmark program " + program.string() +
                     " is missing: `make bench` installs its baseline libraries and builds it");
  }
  std::vector<std::string> storage{program.string()};
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  argv.reserve(storage.size() + 1);
  for (std::string& arg : storage) argv.push_back(arg.data());
  argv.push_back(nullptr);
  ::execv(program.c_str(), argv.data());
  throw InputError("cannot run " + program.string() + ": " + std::strerror(errno));
}

}  // namespace keepout::apps
