#pragma once

// The command line of keepout_node and keepout_guard: [--config FILE.yaml], or --help.

#include <iostream>
#include <optional>
#include <string>

namespace keepout::ros_node {

/// Reads argv (after ros::init has taken its own arguments). Returns the exit status to leave
/// with (0 after --help, 2 after an unexpected argument, with `usage` printed), or nullopt to go
/// on with *config_path set (empty without --config).
inline std::optional<int> ParseConfigArgs(int argc, char** argv, const char* program,
                                          const char* usage, std::string* config_path) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << usage;
      return 0;
    }
    if (arg == "--config" && i + 1 < argc) {
      *config_path = argv[++i];
    } else {
      std::cerr << program << ": error: unexpected argument '" << arg << "'\n" << usage;
      return 2;
    }
  }
  return std::nullopt;
}

}  // namespace keepout::ros_node
