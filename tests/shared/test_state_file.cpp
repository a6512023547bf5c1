// Durable state files: round trip, a missing file, a file that is there but wrong, a folder
// made on the way, and a write that cannot happen leaving the old file whole.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "triton/state_file.hpp"

namespace {

std::string temp_dir(const std::string& name) {
  const std::string d = testing::TempDir() + "/state-" + std::to_string(::getpid()) + "-" + name;
  std::filesystem::remove_all(d);
  return d;
}

std::string message_of(const std::string& path, std::size_t count) {
  try {
    (void)triton::read_state_numbers(path, count);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(StateFile, RoundTripInANewFolderAndAMissingFileIsNone) {
  const std::string dir = temp_dir("rt");
  const std::string path = dir + "/sub/counter.state";
  EXPECT_FALSE(triton::read_state_numbers(path, 2).has_value());
  std::string why;
  ASSERT_TRUE(triton::write_state_numbers(path, {7, 4294967296ULL}, &why)) << why;
  const auto n = triton::read_state_numbers(path, 2);
  ASSERT_TRUE(n.has_value());
  EXPECT_EQ((*n)[0], 7u);
  EXPECT_EQ((*n)[1], 4294967296ULL);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
  ASSERT_TRUE(triton::write_state_numbers(path, {8, 9}));
  EXPECT_EQ(triton::read_state_numbers(path, 2)->at(0), 8u);
}

TEST(StateFile, AFileThatIsThereButWrongNamesItselfAndTheProblem) {
  const std::string dir = temp_dir("bad");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/s.state";
  std::ofstream(path) << "12 x\n";
  std::string m = message_of(path, 2);
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find("'x' is not an unsigned integer"), std::string::npos) << m;
  std::ofstream(path) << "12\n";
  m = message_of(path, 2);
  EXPECT_NE(m.find("holds 1 numbers, 2 expected"), std::string::npos) << m;
  std::ofstream(path) << "";  // truncated, e.g. by a crash of an older writer
  EXPECT_NE(message_of(path, 1).find("holds 0 numbers"), std::string::npos);
  std::ofstream(path) << "-3\n";
  EXPECT_NE(message_of(path, 1).find("'-3' is not an unsigned integer"), std::string::npos);
}

TEST(StateFile, AWriteThatCannotHappenSaysWhyAndLeavesTheOldFile) {
  const std::string dir = temp_dir("ro");
  const std::string path = dir + "/s.state";
  ASSERT_TRUE(triton::write_state_numbers(path, {5}));
  // The temporary cannot be made where a folder of that name stands.
  std::filesystem::create_directories(path + ".tmp");
  std::string why;
  EXPECT_FALSE(triton::write_state_numbers(path, {6}, &why));
  EXPECT_NE(why.find(path), std::string::npos) << why;
  EXPECT_NE(why.find("cannot create"), std::string::npos) << why;
  EXPECT_EQ(triton::read_state_numbers(path, 1)->at(0), 5u);
}
