#include "keepout/common/atomic_file.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <gtest/gtest.h>

#include "keepout/common/error.h"

namespace keepout {
namespace {

namespace fs = std::filesystem;

std::string ReadAll(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class AtomicFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("keepout_atomic_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(AtomicFileTest, WritesContent) {
  const fs::path path = dir_ / "a.txt";
  WriteFileAtomically(path, [](std::ostream& out) { out << "hello\n"; });
  EXPECT_EQ(ReadAll(path), "hello\n");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(AtomicFileTest, FailureLeavesNothingAndKeepsOldFile) {
  const fs::path fresh = dir_ / "fresh.txt";
  EXPECT_THROW(WriteFileAtomically(fresh,
                                   [](std::ostream& out) {
                                     out << "partial";
                                     throw std::runtime_error("boom");
                                   }),
               std::runtime_error);
  EXPECT_FALSE(fs::exists(fresh));

  const fs::path old = dir_ / "old.txt";
  WriteFileAtomically(old, [](std::ostream& out) { out << "old"; });
  EXPECT_THROW(WriteFileAtomically(old,
                                   [](std::ostream& out) {
                                     out << "new";
                                     throw std::runtime_error("boom");
                                   }),
               std::runtime_error);
  EXPECT_EQ(ReadAll(old), "old");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(AtomicFileTest, MissingDirectoryNamesThePath) {
  const fs::path path = dir_ / "no_such_dir" / "x.txt";
  try {
    WriteFileAtomically(path, [](std::ostream& out) { out << "x"; });
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_dir"), std::string::npos) << e.what();
  }
}

TEST_F(AtomicFileTest, SeveralFilesAreAllOrNone) {
  const fs::path a = dir_ / "a.txt", b = dir_ / "b.txt";
  WriteFileAtomically(a, std::string_view("old a"));
  // The third cannot be created: neither the new a nor b appears, and no temporary is left.
  EXPECT_THROW(WriteFilesAtomically({{a, "new a"}, {b, "b"}, {dir_ / "no_such_dir" / "c", "c"}}),
               InputError);
  EXPECT_EQ(ReadAll(a), "old a");
  EXPECT_FALSE(fs::exists(b));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
  WriteFilesAtomically({{a, "new a"}, {b, "b"}});
  EXPECT_EQ(ReadAll(a), "new a");
  EXPECT_EQ(ReadAll(b), "b");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 2);
}

}  // namespace
}  // namespace keepout
