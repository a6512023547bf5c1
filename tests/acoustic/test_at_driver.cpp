// The AT framer and the modem driver: binary data with "\r\n" inside, bytes
// arriving one at a time, busy until DELIVEREDIM/FAILEDIM, refusals, garbage.
#include <gtest/gtest.h>

#include "triton/acoustic/at_driver.hpp"

using namespace triton::acoustic;

TEST(AcousticAt, FramerKeepsBinaryDataWithLineEndsInsideWhateverTheFragmentation) {
  RecvIm r;
  r.src = 2;
  r.dest = 1;
  r.data = {'a', '\r', '\n', ',', 0, 0xFF, '\r', '\n'};
  SendIm s{2, true, {'\r', '\n', 'x'}};
  const std::string stream = "OK\r\n" + format_recvim(r) + "\r\n" + "DELIVEREDIM,2\r\n" +
                             format_sendim(s) + "\r\n" + "\r\nFAILEDIM,2\r\n";
  for (std::size_t chunk : {std::size_t{1}, std::size_t{3}, stream.size()}) {
    AtFramer f;
    std::vector<std::string> lines;
    for (std::size_t i = 0; i < stream.size(); i += chunk) {
      f.feed(stream.data() + i, std::min(chunk, stream.size() - i));
      while (auto l = f.next())
        lines.push_back(*l);
    }
    ASSERT_EQ(lines.size(), 5U) << "chunk " << chunk;
    EXPECT_EQ(lines[0], "OK");
    auto back = parse_recvim(lines[1]);
    ASSERT_TRUE(back);
    EXPECT_EQ(back->data, r.data);
    EXPECT_EQ(parse_deliveredim(lines[2]), 2U);
    auto sb = parse_sendim(lines[3]);
    ASSERT_TRUE(sb);
    EXPECT_EQ(sb->data, s.data);
    EXPECT_EQ(parse_failedim(lines[4]), 2U);
  }
  // Garbage without a terminator is dropped once it exceeds the line limit.
  AtFramer f;
  const std::string junk(AtFramer::kMaxLine + 10, 'z');
  f.feed(junk.data(), junk.size());
  EXPECT_FALSE(f.next());
  EXPECT_EQ(f.dropped(), 1U);
  f.feed("OK\r\n", 4);
  EXPECT_EQ(f.next(), "OK");
}

// A modem that never answers used to keep the driver busy for ever, the link wedged; one that
// answers ERROR was sent the same frame again at once, in a loop.
TEST(AcousticAt, AHungModemIsGivenUpAndRefusalsBackOff) {
  ModemDriver d(2, {10.0, 0.5, 2.0});
  ASSERT_NE(d.send({1}, true, 100.0), "");
  EXPECT_TRUE(d.busy(109.9));
  EXPECT_FALSE(d.busy(110.1));  // no OK, no DELIVEREDIM in 10 s: given up
  EXPECT_EQ(d.counts().timed_out, 1U);
  EXPECT_NE(d.send({2}, true, 110.1), "");  // the link goes on
  // Refusals in a row wait 0.5, 1, 2, 2 s.
  double t = 110.1;
  for (double wait : {0.5, 1.0, 2.0, 2.0}) {
    d.feed("ERROR BUSY\r\n", 12);
    EXPECT_TRUE(d.busy(t + wait - 0.01)) << wait;
    EXPECT_FALSE(d.busy(t + wait)) << wait;
    t += wait;
    const auto again = d.take_refused();
    ASSERT_TRUE(again.has_value());
    ASSERT_NE(d.send(*again, true, t), "");
  }
  // A delivery resets the backoff.
  d.feed("DELIVEREDIM,2\r\n", 15);
  ASSERT_NE(d.send({3}, true, t), "");
  d.feed("ERROR\r\n", 7);
  EXPECT_FALSE(d.busy(t + 0.5));
  EXPECT_THROW(ModemDriver(2, {0.0, 0.5, 2.0}), std::invalid_argument);
  EXPECT_THROW(ModemDriver(2, {10.0, 0.5, 0.1}), std::invalid_argument);
}

TEST(AcousticAt, DriverIsBusyUntilTheModemReportsAndCountsEverything) {
  ModemDriver d(2);
  const std::string line = d.send({1, 2, 3}, true, 0.0);
  EXPECT_EQ(line, format_sendim({2, true, {1, 2, 3}}) + "\r\n");
  EXPECT_TRUE(d.busy(0.0));
  EXPECT_EQ(d.send({4}, true, 0.0), "");  // one instant message at a time
  auto ev = d.feed("OK\r\n", 4);
  EXPECT_TRUE(ev.empty());
  EXPECT_TRUE(d.busy(0.5));  // with ack: busy until DELIVEREDIM/FAILEDIM
  RecvIm r;
  r.src = 2;
  r.dest = 1;
  r.data = {9, 9};
  const std::string in = "DELIVEREDIM,2\r\n" + format_recvim(r) + "\r\nnonsense\r\n";
  ev = d.feed(in.data(), in.size());
  ASSERT_EQ(ev.size(), 2U);
  EXPECT_EQ(ev[0].kind, ModemDriver::Event::Kind::kDelivered);
  EXPECT_EQ(ev[1].kind, ModemDriver::Event::Kind::kReceived);
  EXPECT_EQ(ev[1].payload, r.data);
  EXPECT_FALSE(d.busy(1.0));
  EXPECT_NE(d.send({5}, false, 1.0), "");
  ev = d.feed("ERROR BUSY\r\n", 12);
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].kind, ModemDriver::Event::Kind::kRefused);
  // The refused payload waits out its backoff (0.5 s), then is handed back once, for a resend.
  EXPECT_TRUE(d.busy(1.2));
  EXPECT_FALSE(d.busy(1.6));
  EXPECT_EQ(d.take_refused(), Bytes{5});
  EXPECT_FALSE(d.take_refused().has_value());
  EXPECT_NE(d.send({6}, false, 3.0), "");
  d.feed("OK\r\n", 4);
  EXPECT_FALSE(d.busy(3.0));  // without ack: done once the modem took it
  EXPECT_EQ(d.send(Bytes(65, 0), true, 3.0), "");
  EXPECT_EQ(d.counts().sent, 3U);
  EXPECT_EQ(d.counts().delivered, 1U);
  EXPECT_EQ(d.counts().received, 1U);
  EXPECT_EQ(d.counts().refused, 1U);
  EXPECT_EQ(d.counts().malformed, 1U);
}
