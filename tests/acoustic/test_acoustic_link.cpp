#include <gtest/gtest.h>

#include "triton/acoustic/link.hpp"
#include "triton/config.hpp"
#include "triton/config/sim.pb.h"
#include "triton_test_paths.hpp"

using namespace triton;
using namespace triton::acoustic;

namespace {
config::AcousticLinkConfig link_config() {
  return triton::config::parse<config::AcousticLinkConfig>(
      "command_ttl_s: 60 status_ttl_s: 5 usbl_ttl_s: 10 retry_interval_s: 3 "
      "max_status_queued: 2 max_queued: 6 dedup_window: 4",
      "test");
}
Bytes tag(std::uint8_t x) {
  return Bytes{x};
}
}  // namespace

TEST(AcousticLink, QueueSendsAbortFirstThenCommandsThenStatusNewestFirst) {
  LinkQueue q(link_config());
  ASSERT_TRUE(q.push(Priority::kStatus, tag(1), 0.0));
  ASSERT_TRUE(q.push(Priority::kCommand, tag(2), 0.1));
  ASSERT_TRUE(q.push(Priority::kUsbl, tag(3), 0.2));
  ASSERT_TRUE(q.push(Priority::kStatus, tag(4), 0.3));
  ASSERT_TRUE(q.push(Priority::kCommand, tag(5), 0.4));
  ASSERT_TRUE(q.push(Priority::kAbort, tag(6), 0.5));
  std::vector<int> order;
  while (auto f = q.pop(1.0))
    order.push_back(f->bytes[0]);
  EXPECT_EQ(order, (std::vector<int>{6, 2, 5, 3, 4, 1}));
  EXPECT_EQ(q.counts().popped, 6u);
}

TEST(AcousticLink, QueueDropsStaleAndSupersededStatus) {
  LinkQueue q(link_config());
  ASSERT_TRUE(q.push(Priority::kStatus, tag(1), 0.0));
  ASSERT_TRUE(q.push(Priority::kStatus, tag(2), 1.0));
  ASSERT_TRUE(q.push(Priority::kStatus, tag(3), 2.0));  // max 2 status: 1 is superseded
  EXPECT_EQ(q.counts().superseded, 1u);
  ASSERT_TRUE(q.push(Priority::kCommand, tag(9), 2.0));
  auto f = q.pop(6.5);  // status 2 (expires 6.0) is stale by now
  ASSERT_TRUE(f);
  EXPECT_EQ(f->bytes[0], 9);
  f = q.pop(6.5);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->bytes[0], 3);
  EXPECT_EQ(q.counts().expired, 1u);
  EXPECT_FALSE(q.pop(100.0));
}

TEST(AcousticLink, FullQueueEvictsLessImportantFramesOnly) {
  LinkQueue q(link_config());  // max_queued 6
  for (std::uint8_t i = 0; i < 6; ++i)
    ASSERT_TRUE(q.push(Priority::kCommand, tag(i), 0.0));
  EXPECT_FALSE(q.push(Priority::kStatus, tag(50), 0.0));
  EXPECT_FALSE(q.push(Priority::kCommand, tag(51), 0.0));
  EXPECT_TRUE(q.push(Priority::kAbort, tag(52), 0.0));  // evicts the oldest command
  EXPECT_EQ(q.counts().rejected_full, 2u);
  EXPECT_EQ(q.counts().evicted, 1u);
  EXPECT_EQ(q.pop(0.0)->bytes[0], 52);
  std::vector<int> rest;
  while (auto f = q.pop(0.0))
    rest.push_back(f->bytes[0]);
  EXPECT_EQ(rest, (std::vector<int>{1, 2, 3, 4, 5}));
}

TEST(AcousticLink, RetryResendsUntilAckedOrTtl) {
  CommandRetry r(link_config());  // retry every 3 s, TTL 60 s
  ASSERT_TRUE(r.submit(7, 0.0));
  EXPECT_FALSE(r.submit(7, 0.5));
  ASSERT_TRUE(r.submit(8, 0.0, 5.0));
  auto d = r.update(0.0);
  EXPECT_EQ(d.send, (std::vector<std::uint32_t>{7, 8}));
  EXPECT_TRUE(r.update(2.9).send.empty());
  EXPECT_EQ(r.update(3.0).send.size(), 2u);
  const auto rt = r.on_ack(7, 4.0);
  ASSERT_TRUE(rt);
  EXPECT_DOUBLE_EQ(*rt, 4.0);
  EXPECT_FALSE(r.on_ack(7, 4.5));  // duplicate ack
  d = r.update(6.0);
  EXPECT_TRUE(d.send.empty());
  EXPECT_EQ(d.failed, (std::vector<std::uint32_t>{8}));
  EXPECT_EQ(r.pending(), 0u);
  EXPECT_EQ(r.transmissions(), 4u);
}

TEST(AcousticLink, DuplicateFilterRemembersResultsInAWindow) {
  DuplicateFilter f(link_config());  // window 4 per issuer
  EXPECT_FALSE(f.seen("op", 1));
  f.record("op", 1, cmd::RESULT_ACCEPTED);
  f.record("gw", 1, cmd::RESULT_DENIED);
  EXPECT_EQ(f.seen("op", 1), cmd::RESULT_ACCEPTED);
  EXPECT_EQ(f.seen("gw", 1), cmd::RESULT_DENIED);
  for (std::uint32_t s = 2; s <= 5; ++s)
    f.record("op", s, cmd::RESULT_DONE);
  EXPECT_FALSE(f.seen("op", 1));  // fell out of the window
  EXPECT_EQ(f.seen("op", 5), cmd::RESULT_DONE);
}

// The shipped config loads against the schema and every component accepts it.
TEST(AcousticConfig, ShippedConfigBuildsEveryComponent) {
  const auto cfg = triton::config::load<config::AcousticConfig>(triton::test::source_dir() +
                                                                "/config/acoustic/acoustic.pbtxt");
  EXPECT_DOUBLE_EQ(cfg.emulator().bit_rate_bps(), 1000.0);
  EXPECT_EQ(cfg.emulator().max_payload_bytes(), 64u);
  EXPECT_NO_THROW(LinkQueue{cfg.link()});
  EXPECT_NO_THROW(CommandRetry{cfg.link()});
  EXPECT_NO_THROW(DuplicateFilter{cfg.link()});
  EXPECT_NE(cfg.usbl().vehicle_address(), cfg.usbl().panel_address());
  // One set of addresses: the vehicle's modem is its USBL transponder, and the simulated
  // deployment (SimUsbl's defaults, which the scenarios keep) uses the same numbers.
  EXPECT_EQ(cfg.usbl().vehicle_address(), cfg.emulator().vehicle_address());
  EXPECT_NE(cfg.usbl().panel_address(), cfg.emulator().surface_address());
  const config::SimUsbl sim_usbl;
  EXPECT_EQ(sim_usbl.vehicle_id(), cfg.usbl().vehicle_address());
  EXPECT_EQ(sim_usbl.panel_id(), cfg.usbl().panel_address());
  EXPECT_EQ(config::SimPanel().transponder_id(), cfg.usbl().panel_address());
  EXPECT_THROW(triton::config::parse<config::AcousticConfig>("emulator { bit_rate_bps: 0 }"),
               triton::config::ConfigError);
}
