// Durable state files: round trip, a missing file, a file that is there but wrong, a folder
// made on the way, and a write that cannot happen leaving the old file whole.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "triton/ledger_file.hpp"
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

// The vehicle's command ledger on disk: acks read back in order after a restart, a torn last
// record (a power loss during an append) cut off, a record that is not an ack refused with the
// file's name, and the file compacted to the newest `capacity` acks.
namespace {
triton::cmd::Ack ack_of(int i) {
  triton::cmd::Ack a;
  a.set_issuer("alice");
  a.set_command_id("alice-" + std::to_string(i));
  a.set_result(triton::cmd::RESULT_ACCEPTED);
  return a;
}
}  // namespace

TEST(LedgerFile, AcksSurviveARestartATornEndIsCutAndTheFileStaysBounded) {
  const std::string dir = temp_dir("ledger");
  const std::string path = dir + "/vehicle/ledger.bin";
  {
    triton::LedgerFile f(path, 4);
    EXPECT_TRUE(f.loaded().empty());
    for (int i = 0; i < 3; ++i)
      ASSERT_TRUE(f.append(ack_of(i)));
  }
  {
    triton::LedgerFile f(path, 4);
    ASSERT_EQ(f.loaded().size(), 3U);
    EXPECT_EQ(f.loaded()[0].command_id(), "alice-0");
    EXPECT_EQ(f.loaded()[2].command_id(), "alice-2");
    EXPECT_FALSE(f.torn());
  }
  // A power loss in the middle of an append: half a record at the end.
  const auto whole = std::filesystem::file_size(path);
  {
    std::ofstream out(path, std::ios::app | std::ios::binary);
    const std::string r = ack_of(3).SerializeAsString();
    out << static_cast<char>(r.size()) << r.substr(0, r.size() / 2);
  }
  {
    triton::LedgerFile f(path, 4);
    EXPECT_TRUE(f.torn());
    EXPECT_EQ(f.loaded().size(), 3U);
    EXPECT_EQ(std::filesystem::file_size(path), whole);
    // Appends go on after the cut.
    for (int i = 3; i < 20; ++i)
      ASSERT_TRUE(f.append(ack_of(i)));
    EXPECT_LE(f.records(), 8U);  // compacted at twice the capacity
  }
  {
    triton::LedgerFile f(path, 4);
    ASSERT_EQ(f.loaded().size(), 4U);
    EXPECT_EQ(f.loaded().front().command_id(), "alice-16");
    EXPECT_EQ(f.loaded().back().command_id(), "alice-19");
    EXPECT_LE(f.records(), 8U);
  }
  // Not a ledger: refused with the file and where.
  {
    std::ofstream out(dir + "/bad.bin", std::ios::binary);
    out << '\x03' << "\xff\xff\xff";
  }
  try {
    triton::LedgerFile f(dir + "/bad.bin", 4);
    ADD_FAILURE() << "a file of garbage was taken as a ledger";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.bin': record at byte 0 is not a triton.cmd.Ack"),
              std::string::npos)
        << e.what();
  }
}
