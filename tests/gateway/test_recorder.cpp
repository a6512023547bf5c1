// The gateway's recorder: a recording split into files of a bounded size, each a complete MCAP
// with its own schemas and channels, the oldest deleted to stay within a budget, and a bad
// configuration refused with the field and value.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "triton/gateway/recorder.hpp"
#include "triton/mcap/mcap.hpp"

using namespace triton;

namespace {

std::string temp_dir(const std::string& name) {
  const std::string d = testing::TempDir() + "/recorder-" + std::to_string(::getpid()) + "-" + name;
  std::filesystem::remove_all(d);
  return d;
}

gateway::RecorderConfig small(const std::string& path) {
  gateway::RecorderConfig c;
  c.path = path;
  c.writer.chunk_size = 4096;
  c.split_bytes = 16 * 1024;
  return c;
}

std::string payload(int i) {
  return "message " + std::to_string(i) + " " + std::string(400, static_cast<char>('a' + i % 26));
}

struct FileContents {
  bool complete = false;
  std::vector<std::string> topics;  // per message
  std::vector<std::string> data;
  std::vector<std::string> schema_names;
};

FileContents read_file(const std::string& path) {
  FileContents f;
  mcap::Reader r(path);
  mcap::Message m;
  while (r.next(&m)) {
    f.topics.push_back(r.topic(m));
    f.data.push_back(m.data);
  }
  f.complete = r.complete();
  EXPECT_EQ(r.error(), "") << path;
  for (const auto& [id, s] : r.schemas())
    f.schema_names.push_back(s.name);
  return f;
}

}  // namespace

TEST(Recorder, SplitsIntoCompleteFilesEachWithItsOwnSchemas) {
  const std::string dir = temp_dir("split");
  gateway::Recorder rec(small(dir + "/dive.mcap"));
  for (int i = 0; i < 300; ++i) {
    rec.record(i % 2 == 0 ? "tlm.nav" : "tlm.mission", payload(i), 100 + 0.1 * i,
               gateway::Recorder::kVehicleToSurface);
    if (i % 10 == 9) {
      ASSERT_TRUE(rec.flush());
    }
  }
  rec.close();
  EXPECT_FALSE(rec.failed());
  EXPECT_EQ(rec.messages(), 300U);
  ASSERT_GE(rec.files().size(), 5U);
  EXPECT_EQ(rec.files()[0], dir + "/dive.mcap");
  EXPECT_EQ(rec.files()[1], dir + "/dive.1.mcap");
  EXPECT_EQ(rec.files()[2], dir + "/dive.2.mcap");
  EXPECT_EQ(rec.path(), rec.files().back());
  EXPECT_EQ(rec.deleted_files(), 0U);
  std::vector<std::string> all;
  for (const auto& path : rec.files()) {
    const auto f = read_file(path);
    EXPECT_TRUE(f.complete) << path;
    // Split once the data reach the size: then the summary (schemas again, indexes) ends it.
    EXPECT_LT(std::filesystem::file_size(path), 2 * 16 * 1024) << path;
    ASSERT_FALSE(f.data.empty()) << path;
    EXPECT_EQ(f.schema_names, (std::vector<std::string>{"triton.telemetry.NavState",
                                                        "triton.telemetry.MissionStatus"}))
        << path;
    for (std::size_t i = 0; i < f.data.size(); ++i) {
      EXPECT_EQ(f.topics[i], (all.size() % 2 == 0) ? "tlm.nav" : "tlm.mission");
      all.push_back(f.data[i]);
    }
  }
  ASSERT_EQ(all.size(), 300U);
  for (int i = 0; i < 300; ++i)
    ASSERT_EQ(all[static_cast<std::size_t>(i)], payload(i));
}

TEST(Recorder, KeepsTheNewestFilesWithinTheBudget) {
  const std::string dir = temp_dir("keep");
  auto cfg = small(dir + "/dive.mcap");
  cfg.keep_bytes = 48 * 1024;
  gateway::Recorder rec(cfg);
  for (int i = 0; i < 1000; ++i) {
    rec.record("tlm.nav", payload(i), 0.1 * i, gateway::Recorder::kVehicleToSurface);
    if (i % 10 == 9) {
      ASSERT_TRUE(rec.flush());
    }
  }
  rec.close();
  EXPECT_EQ(rec.messages(), 1000U);
  EXPECT_GT(rec.deleted_files(), 10U);
  std::uintmax_t total = 0;
  for (const auto& path : rec.files())
    total += std::filesystem::file_size(path);
  EXPECT_LE(total, cfg.keep_bytes);
  EXPECT_GE(rec.files().size(), 2U);
  // What is left is the end of the recording, whole and in order; the start is gone.
  EXPECT_FALSE(std::filesystem::exists(dir + "/dive.mcap"));
  std::vector<std::string> tail;
  for (const auto& path : rec.files()) {
    const auto f = read_file(path);
    EXPECT_TRUE(f.complete) << path;
    tail.insert(tail.end(), f.data.begin(), f.data.end());
  }
  ASSERT_FALSE(tail.empty());
  const int first = 1000 - static_cast<int>(tail.size());
  for (std::size_t i = 0; i < tail.size(); ++i)
    ASSERT_EQ(tail[i], payload(first + static_cast<int>(i)));
  std::size_t on_disk = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    on_disk += e.path().extension() == ".mcap" ? 1 : 0;
  EXPECT_EQ(on_disk, rec.files().size());
}

TEST(Recorder, ABadConfigurationIsRefusedWithTheValue) {
  const std::string dir = temp_dir("bad");
  auto expect_refused = [](const gateway::RecorderConfig& c, const std::string& what) {
    try {
      gateway::Recorder r(c);
      ADD_FAILURE() << "accepted; expected: " << what;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  auto c = small(dir + "/x.mcap");
  c.split_bytes = 100;
  expect_refused(c, "split_bytes (100) is below the chunk size (4096)");
  c = small(dir + "/x.mcap");
  c.keep_bytes = 8192;
  expect_refused(c, "keep_bytes (8192) is below split_bytes (16384)");
  c = small("");
  expect_refused(c, "path is empty");
  EXPECT_THROW(gateway::Recorder(small("/proc/no-such-dir/x.mcap")), std::runtime_error);
}

TEST(Recorder, FilePathsNumberTheStem) {
  EXPECT_EQ(gateway::Recorder::file_path("a/dive.mcap", 0), "a/dive.mcap");
  EXPECT_EQ(gateway::Recorder::file_path("a/dive.mcap", 12), "a/dive.12.mcap");
  EXPECT_EQ(gateway::Recorder::file_path("dive", 3), "dive.3");
}
