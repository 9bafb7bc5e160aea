// keepout_fuzz_seeds DIR: writes each target's seeds to DIR/<target>/ (scripts/fuzz.sh's corpus).

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "fuzz/harness.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: keepout_fuzz_seeds DIR\n");
    return 2;
  }
  for (const keepout::fuzz::Target& target : keepout::fuzz::Targets()) {
    const std::filesystem::path dir = std::filesystem::path(argv[1]) / target.name;
    std::filesystem::create_directories(dir);
    for (const auto& [name, bytes] : keepout::fuzz::Seeds(target.name)) {
      std::ofstream out(dir / name, std::ios::binary);
      out << bytes;
      if (!out) {
        std::fprintf(stderr, "keepout_fuzz_seeds: cannot write %s\n", (dir / name).c_str());
        return 1;
      }
    }
  }
  return 0;
}
