// Replays every harness's seeds, the inputs kept under fuzz/<target>/regressions/ (each one a
// defect the fuzzer found, fixed), and the shared real data, through the same harness functions
// the libFuzzer targets run. A harness aborts on a broken promise, so a regression kills this
// test in any build, with or without sanitizers.

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>

#include "fuzz/harness.h"

namespace keepout::fuzz {
namespace {

namespace fs = std::filesystem;

std::string Bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(FuzzRegressionsTest, EverySeedIsAcceptedByItsReaders) {
  for (const Target& target : Targets()) {
    const auto seeds = Seeds(target.name);
    EXPECT_FALSE(seeds.empty()) << target.name;
    for (const auto& [name, bytes] : seeds) {
      // A seed that every reader refused would start the fuzzer from junk.
      EXPECT_GE(target.run(bytes), 1) << target.name << "/" << name;
    }
  }
}

TEST(FuzzRegressionsTest, KeptInputsStayFixed) {
  int replayed = 0;
  for (const Target& target : Targets()) {
    const fs::path dir = fs::path(KEEPOUT_FUZZ_DIR) / target.name / "regressions";
    if (!fs::is_directory(dir)) continue;
    for (const auto& entry : fs::directory_iterator(dir)) {
      if (!entry.is_regular_file() || entry.path().filename() == "README.md") continue;
      SCOPED_TRACE(entry.path().string());
      target.run(Bytes(entry.path()));  // a crash, an abort or an escaped exception fails
      ++replayed;
    }
  }
  std::printf("replayed %d kept inputs\n", replayed);
  EXPECT_GT(replayed, 0) << "no inputs under " << KEEPOUT_FUZZ_DIR << "/*/regressions";
}

// The real files in ../shared/data go through the harnesses' checks (round trips through our
// writers) too: the clouds, meshes and calibrations made by other people's tools.
TEST(FuzzRegressionsTest, SharedRealDataPassesTheHarnessChecks) {
  const fs::path data(KEEPOUT_SHARED_DATA_DIR);
  if (!fs::is_directory(data)) GTEST_SKIP() << "shared data absent: " << data;
  const std::map<std::string, std::vector<std::string>> by_extension = {
      {".pcd", {"clouds"}}, {".ply", {"clouds", "meshes"}}, {".obj", {"meshes"}},
      {".stl", {"meshes"}}, {".vtk", {"meshes"}},           {".yaml", {"camera_yaml"}}};
  std::map<std::string, int (*)(std::string_view)> run;
  for (const Target& target : Targets()) run[target.name] = target.run;
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(data)) {
    const auto it = by_extension.find(entry.path().extension().string());
    if (!entry.is_regular_file() || it == by_extension.end()) continue;
    const std::string bytes = Bytes(entry.path());
    int accepted = 0;
    for (const std::string& name : it->second) accepted += run.at(name)(bytes);
    EXPECT_GE(accepted, 1) << entry.path() << " was refused by every reader of its kind";
    ++files;
  }
  std::printf("checked %d shared data files\n", files);
  EXPECT_GT(files, 0);
}

}  // namespace
}  // namespace keepout::fuzz
