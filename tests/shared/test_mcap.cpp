// MCAP writer -> reader round trip: every message back in order with its
// channel, times and bytes; schemas are FileDescriptorSets; a file cut
// anywhere (a crash) reads back as a prefix up to the last flushed chunk;
// CRCs are checked; a full disk ends the file readable; a message's location
// reads it again; typed topics write and read back through the typed helpers.
#include <google/protobuf/descriptor.pb.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "triton/hw.pb.h"
#include "triton/mcap/mcap.hpp"
#include "triton/mcap/typed.hpp"
#include "triton/msg/topics.hpp"
#include "triton/telemetry.pb.h"
#include "triton_test_files.hpp"

using namespace triton;

namespace {

std::string temp_path(const std::string& name) {
  return testing::TempDir() + "/mcap-" + std::to_string(::getpid()) + "-" + name;
}
using triton::test::slurp;
void spit(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

struct Sent {
  std::uint16_t channel;
  std::uint64_t log_ns;
  std::string data;
};

std::vector<mcap::Message> read_all(const std::string& path, bool* complete = nullptr,
                                    std::string* error = nullptr) {
  mcap::Reader r(path);
  std::vector<mcap::Message> out;
  mcap::Message m;
  while (r.next(&m))
    out.push_back(m);
  if (complete != nullptr)
    *complete = r.complete();
  if (error != nullptr)
    *error = r.error();
  return out;
}

}  // namespace

TEST(Mcap, Crc32KnownValue) {
  EXPECT_EQ(mcap::crc32_update(0, "123456789"), 0xCBF43926U);
  // Incremental = whole.
  EXPECT_EQ(mcap::crc32_update(mcap::crc32_update(0, "1234"), "56789"), 0xCBF43926U);
}

TEST(Mcap, RoundTripEveryMessageSchemasAndChannels) {
  const std::string path = temp_path("rt.mcap");
  std::vector<Sent> sent;
  {
    mcap::Writer::Options o;
    o.chunk_size = 4096;  // several chunks
    mcap::Writer w(path, o);
    const auto nav_schema = w.add_schema(telemetry::NavState::descriptor());
    EXPECT_EQ(w.add_schema(telemetry::NavState::descriptor()), nav_schema);
    const auto hb_schema = w.add_schema(telemetry::Heartbeat::descriptor());
    const auto nav = w.add_channel("tlm.nav", nav_schema, {{"direction", "vehicle->surface"}});
    const auto hb = w.add_channel("tlm.heartbeat", hb_schema);
    const auto raw = w.add_channel("unknown.topic", 0);
    std::mt19937_64 rng(7);
    for (int i = 0; i < 1000; ++i) {
      telemetry::NavState n;
      n.mutable_header()->set_seq(static_cast<unsigned>(i));
      n.mutable_header()->set_stamp_s(1.7e9 + i * 0.01);
      n.mutable_p_w_b_m()->set_x(std::uniform_real_distribution<double>(-100, 100)(rng));
      const std::uint16_t ch = i % 10 == 0 ? hb : (i % 33 == 0 ? raw : nav);
      const std::string data = n.SerializeAsString();
      const std::uint64_t t = 1700000000000000000ULL + static_cast<std::uint64_t>(i) * 10000000ULL;
      w.write(ch, t, t - 5, data);
      sent.push_back({ch, t, data});
      if (i == 500) {
        EXPECT_TRUE(w.flush());
      }
    }
    w.close();
    EXPECT_TRUE(w.ok());
    EXPECT_EQ(w.messages(), 1000U);
  }
  bool complete = false;
  std::string error;
  const auto got = read_all(path, &complete, &error);
  EXPECT_TRUE(complete);
  EXPECT_EQ(error, "");
  ASSERT_EQ(got.size(), sent.size());
  std::map<std::uint16_t, std::uint32_t> seq;
  for (std::size_t i = 0; i < got.size(); ++i) {
    EXPECT_EQ(got[i].channel_id, sent[i].channel);
    EXPECT_EQ(got[i].log_time_ns, sent[i].log_ns);
    EXPECT_EQ(got[i].publish_time_ns, sent[i].log_ns - 5);
    EXPECT_EQ(got[i].data, sent[i].data);
    EXPECT_EQ(got[i].sequence, ++seq[got[i].channel_id]);
  }
  mcap::Reader r(path);
  mcap::Message m;
  while (r.next(&m)) {
  }
  ASSERT_EQ(r.channels().size(), 3U);
  EXPECT_EQ(r.channels().at(1).topic, "tlm.nav");
  EXPECT_EQ(r.channels().at(1).metadata.at("direction"), "vehicle->surface");
  EXPECT_EQ(r.channels().at(1).message_encoding, "protobuf");
  EXPECT_EQ(r.channels().at(3).schema_id, 0);
  ASSERT_EQ(r.schemas().size(), 2U);
  const auto& s = r.schemas().at(1);
  EXPECT_EQ(s.name, "triton.telemetry.NavState");
  EXPECT_EQ(s.encoding, "protobuf");
  google::protobuf::FileDescriptorSet fds;
  ASSERT_TRUE(fds.ParseFromString(s.data));
  // Dependencies first, the message's own file last.
  ASSERT_GE(fds.file_size(), 2);
  EXPECT_EQ(fds.file(fds.file_size() - 1).name(), "triton/telemetry.proto");
  bool has_common = false;
  for (const auto& f : fds.file())
    has_common = has_common || f.name() == "triton/common.proto";
  EXPECT_TRUE(has_common);
}

TEST(Mcap, CrashLosesOnlyTheUnflushedChunkAndCutFilesReadAsPrefix) {
  const std::string path = temp_path("crash.mcap");
  std::string snapshot;
  std::vector<std::string> data;
  {
    mcap::Writer w(path);
    const auto ch = w.add_channel("tlm.nav", w.add_schema(telemetry::NavState::descriptor()));
    for (int i = 0; i < 50; ++i) {
      data.push_back("message " + std::to_string(i));
      w.write(ch, static_cast<std::uint64_t>(i + 1) * 1000, 0, data.back());
      if (i == 29) {
        ASSERT_TRUE(w.flush());
        snapshot = slurp(path);  // what a crash right now would leave
      }
    }
  }  // destructor closes
  spit(path + ".cut", snapshot);
  bool complete = true;
  std::string error;
  auto got = read_all(path + ".cut", &complete, &error);
  EXPECT_FALSE(complete);
  EXPECT_EQ(error, "");
  ASSERT_EQ(got.size(), 30U);
  EXPECT_EQ(got.back().data, "message 29");
  EXPECT_EQ(read_all(path).size(), 50U);

  // Cut the complete file at every length: never a crash, always a prefix.
  const std::string full = slurp(path);
  std::size_t last = 0;
  const std::size_t step = std::max<std::size_t>(1, full.size() / 500);
  for (std::size_t n = 8 + 9; n < full.size(); n += step) {
    spit(path + ".cut", full.substr(0, n));
    got = read_all(path + ".cut", &complete);
    EXPECT_FALSE(complete);
    EXPECT_GE(got.size(), last);
    last = got.size();
    for (std::size_t i = 0; i < got.size(); ++i)
      ASSERT_EQ(got[i].data, data[i]);
  }
  EXPECT_EQ(last, 50U);
  spit(path + ".cut", full.substr(0, 4));
  EXPECT_THROW(mcap::Reader(path + ".cut"), std::runtime_error);
}

// A disk that fills up (here the kernel's file size limit, which fails a write with EFBIG as a
// full disk fails it with ENOSPC) stops the writer: the file is cut back to the last chunk
// that reached it whole and ended with a data end and footer, so it reads complete, with
// every message kept, and the writer counts the rest as dropped.
TEST(Mcap, FullDiskEndsTheFileReadableAtTheLastWholeChunk) {
  const std::string path = temp_path("full.mcap");
  constexpr rlim_t kLimit = 40000;
  constexpr int kAttempted = 1000;
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::close(fds[0]);
    rlimit lim{kLimit, kLimit};
    ::setrlimit(RLIMIT_FSIZE, &lim);
    std::signal(SIGXFSZ, SIG_IGN);
    std::string report;
    {
      mcap::Writer::Options o;
      o.chunk_size = 2048;
      mcap::Writer w(path, o);
      const auto ch = w.add_channel("t", w.add_schema(telemetry::NavState::descriptor()));
      for (int i = 0; i < kAttempted; ++i) {
        w.write(ch, static_cast<std::uint64_t>(i + 1), 0,
                "message " + std::to_string(i) + std::string(200, 'x'));
        if (i % 5 == 4)
          w.flush();
      }
      w.close();
      report = std::to_string(w.messages_kept()) + " " + std::to_string(w.dropped()) + " " +
               (w.ok() ? "ok " : "failed ") + w.error();
    }
    const auto n = ::write(fds[1], report.data(), report.size());
    ::_exit(n == static_cast<ssize_t>(report.size()) ? 0 : 1);
  }
  ::close(fds[1]);
  std::string report;
  char buf[512];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;)
    report.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << report;
  std::istringstream in(report);
  std::uint64_t kept = 0, dropped = 0;
  std::string state;
  in >> kept >> dropped >> state;
  EXPECT_EQ(state, "failed") << report;
  EXPECT_NE(report.find("File too large"), std::string::npos) << report;
  EXPECT_GT(kept, 0U);
  EXPECT_EQ(kept + dropped, static_cast<std::uint64_t>(kAttempted));
  EXPECT_LE(slurp(path).size(), kLimit);

  bool complete = false;
  std::string error;
  const auto got = read_all(path, &complete, &error);
  EXPECT_TRUE(complete);
  EXPECT_EQ(error, "");
  ASSERT_EQ(got.size(), kept);
  for (std::size_t i = 0; i < got.size(); ++i)
    ASSERT_EQ(got[i].data, "message " + std::to_string(i) + std::string(200, 'x'));
}

// Each message's location reads it again, in any order and from any chunk; a location that
// is not a message's is refused with a reason.
TEST(Mcap, LocationsReadEachMessageAgainInAnyOrder) {
  const std::string path = temp_path("locations.mcap");
  {
    mcap::Writer::Options o;
    o.chunk_size = 1024;
    mcap::Writer w(path, o);
    const auto a = w.add_channel("a", 0);
    const auto b = w.add_channel("b", 0);
    for (int i = 0; i < 300; ++i)
      w.write(i % 3 == 0 ? a : b, static_cast<std::uint64_t>(i), 7, "payload " + std::to_string(i));
  }
  mcap::Reader r(path);
  std::vector<std::pair<mcap::Message, mcap::Location>> seen;
  mcap::Message m;
  mcap::Location at;
  std::set<std::uint64_t> chunks;
  while (r.next(&m, &at)) {
    seen.emplace_back(m, at);
    chunks.insert(at.chunk_offset);
  }
  ASSERT_TRUE(r.complete());
  ASSERT_EQ(seen.size(), 300U);
  EXPECT_GT(chunks.size(), 10U);
  EXPECT_EQ(chunks.count(mcap::Location::kNoChunk), 0U);
  std::mt19937 rng(3);
  std::shuffle(seen.begin(), seen.end(), rng);
  for (const auto& [want, loc] : seen) {
    ASSERT_TRUE(r.read(loc, &m)) << r.error();
    EXPECT_EQ(m.data, want.data);
    EXPECT_EQ(m.channel_id, want.channel_id);
    EXPECT_EQ(m.log_time_ns, want.log_time_ns);
    EXPECT_EQ(m.sequence, want.sequence);
  }
  mcap::Location bad = seen.front().second;
  bad.record_offset += 1;
  EXPECT_FALSE(r.read(bad, &m));
  EXPECT_NE(r.error().find("no message record"), std::string::npos) << r.error();
  bad.chunk_offset = 3;
  EXPECT_FALSE(r.read(bad, &m));
  EXPECT_NE(r.error().find("no chunk at offset 3"), std::string::npos) << r.error();
}

TEST(Mcap, CorruptChunkDetectedByCrc) {
  const std::string path = temp_path("crc.mcap");
  {
    mcap::Writer w(path);
    const auto ch = w.add_channel("t", 0);
    w.write(ch, 1, 1, "hello world, a payload long enough to find");
  }
  std::string bytes = slurp(path);
  const auto at = bytes.find("payload");
  ASSERT_NE(at, std::string::npos);
  bytes[at] = 'P';
  spit(path, bytes);
  std::string error;
  EXPECT_TRUE(read_all(path, nullptr, &error).empty());
  EXPECT_EQ(error, "chunk CRC mismatch");
}

TEST(McapTyped, TopicsRoundTripAtTheirStampsAndOthersAreSkipped) {
  namespace topics = triton::msg::topics;
  const std::string path = temp_path("typed.mcap");
  std::vector<hw::DvlVelocity> dvl(3);
  std::vector<hw::AhrsAttitude> ahrs(2);
  for (std::size_t i = 0; i < dvl.size(); ++i) {
    dvl[i].mutable_header()->set_stamp_s(0.2 * static_cast<double>(i));
    dvl[i].mutable_v_b_mps()->set_x(0.1 * static_cast<double>(i));
  }
  for (std::size_t i = 0; i < ahrs.size(); ++i)
    ahrs[i].mutable_header()->set_stamp_s(1.0 + static_cast<double>(i));
  mcap::write_topics(path, mcap::stamped(topics::kDvl, dvl), mcap::stamped(topics::kAhrs, ahrs));
  // The channels carry their topic and the message's schema; each record its stamp.
  mcap::Reader r(path);
  mcap::Message m;
  ASSERT_TRUE(r.next(&m));
  EXPECT_EQ(r.topic(m), topics::kDvl.name);
  EXPECT_EQ(r.schemas().at(r.channels().at(m.channel_id).schema_id).name, "triton.hw.DvlVelocity");
  EXPECT_EQ(m.log_time_ns, mcap::to_ns(0.0));
  ASSERT_TRUE(r.next(&m));
  EXPECT_EQ(m.log_time_ns, mcap::to_ns(0.2));
  EXPECT_EQ(m.publish_time_ns, m.log_time_ns);
  std::vector<double> v_x;
  mcap::read_topics(path, mcap::on(topics::kDvl, [&](const hw::DvlVelocity& d) {
                      v_x.push_back(d.v_b_mps().x());
                    }));
  EXPECT_EQ(v_x, (std::vector<double>{0.0, 0.1, 0.2}));
  int n_ahrs = 0;
  double last_stamp_s = 0;
  mcap::read_topics(
      path,
      mcap::on(topics::kAhrs,
               [&](const hw::AhrsAttitude& a) {
                 ++n_ahrs;
                 last_stamp_s = a.header().stamp_s();
               }),
      mcap::on(topics::kDepth, [&](const hw::Depth&) { ADD_FAILURE() << "no depth written"; }));
  EXPECT_EQ(n_ahrs, 2);
  EXPECT_DOUBLE_EQ(last_stamp_s, 2.0);
}

TEST(McapTyped, AMessageThatDoesNotParseNamesTheFileTopicAndType) {
  namespace topics = triton::msg::topics;
  const std::string path = temp_path("typed-bad.mcap");
  {
    mcap::Writer w(path);
    w.write(mcap::add_topic(w, topics::kDvl), 1, 1, std::string("\xff\xff\xff", 3));
  }
  try {
    mcap::read_topics(path, mcap::on(topics::kDvl, [](const hw::DvlVelocity&) {}));
    ADD_FAILURE() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(
        std::string(e.what()).find("a hw.dvl message does not parse as triton.hw.DvlVelocity"),
        std::string::npos)
        << e.what();
  }
  EXPECT_THROW(mcap::write_topics("/nonexistent-dir/x.mcap", mcap::stamped(topics::kDvl, {})),
               std::runtime_error);
  // Not a recording at all.
  spit(path, "not mcap");
  EXPECT_THROW(mcap::read_topics(path, mcap::on(topics::kDvl, [](const hw::DvlVelocity&) {})),
               std::runtime_error);
}
