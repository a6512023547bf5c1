#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "triton/acoustic/auth.hpp"
#include "triton_test_hex.hpp"

using namespace triton;
using namespace triton::acoustic;

namespace {

using triton::test::hex;

const IssuerTable kIssuers{"gateway", "operator"};
const Bytes kKey(32, 0x42);

cmd::Command abort_at(double t, std::uint32_t seq) {
  cmd::Command c;
  c.set_issuer("gateway");
  c.set_sequence(seq);
  c.set_issued_s(t);
  c.mutable_abort();
  return c;
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("triton_acoustic_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

}  // namespace

// RFC 4231 test cases 1 and 2.
TEST(AcousticAuth, HmacSha256MatchesRfc4231) {
  const Bytes key1(20, 0x0b);
  const std::string d1 = "Hi There";
  EXPECT_EQ(hex(hmac_sha256(key1, reinterpret_cast<const std::uint8_t*>(d1.data()), d1.size())),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  const std::string k2 = "Jefe";
  const std::string d2 = "what do ya want for nothing?";
  EXPECT_EQ(hex(hmac_sha256(Bytes(k2.begin(), k2.end()),
                            reinterpret_cast<const std::uint8_t*>(d2.data()), d2.size())),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

// The precomputed-key HMAC agrees with OpenSSL's one-shot HMAC and RFC 4231 case 6 (a key
// longer than the SHA-256 block, hashed first).
TEST(AcousticAuth, PrecomputedHmacMatchesOneShotAndRfc4231LongKey) {
  const Bytes long_key(131, 0xaa);
  const std::string d = "Test Using Larger Than Block-Size Key - Hash Key First";
  const auto* p = reinterpret_cast<const std::uint8_t*>(d.data());
  EXPECT_EQ(hex(HmacSha256(long_key).mac(p, d.size())),
            "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
  for (std::size_t klen : {0u, 1u, 16u, 32u, 63u, 64u, 65u, 200u}) {
    Bytes key(klen);
    for (std::size_t i = 0; i < klen; ++i)
      key[i] = static_cast<std::uint8_t>(i * 7 + 1);
    const HmacSha256 mac(key);
    for (std::size_t n : {0u, 12u, 55u, 64u, 100u}) {
      EXPECT_EQ(mac.mac(p, std::min(n, d.size())), hmac_sha256(key, p, std::min(n, d.size())))
          << klen << " " << n;
    }
  }
}

namespace {

// A frame's counter, read back from its seal.
std::uint64_t counter_of(const Bytes& frame) {
  std::uint64_t c = 0;
  for (std::size_t i = frame.size() - kSealBytes; i < frame.size() - kTagBytes; ++i)
    c = (c << 8) | frame[i];
  return c;
}

constexpr std::uint32_t kSurface = 1, kVehicle = 2;
constexpr double kWall = 1.8e9;  // 2027-01-15, a wall clock as the nodes read it

}  // namespace

TEST(AcousticAuth, OpenerAcceptsOnceAndCountsEachKindOfRefusal) {
  config::AcousticAuthConfig cfg;
  cfg.set_max_age_s(60);
  cfg.set_counter_reserve_s(30);
  FrameOpener v(cfg, kKey, kSurface, kVehicle);
  FrameSealer s(kKey, kSurface, kVehicle);
  Bytes body;
  ASSERT_EQ(encode_command(abort_at(kWall, 1), kIssuers, &body), CodecStatus::kOk);
  const Bytes f1 = *s.seal(body, kWall);
  ASSERT_EQ(f1.size(), body.size() + 12);
  EXPECT_EQ(counter_of(f1), static_cast<std::uint64_t>(kWall * 1000));
  Bytes out;
  EXPECT_EQ(v.open(f1, kSurface, kWall + 1, &out), VerifyResult::kAccepted);
  EXPECT_EQ(out, body);
  // The same frame again: the modem repeating a frame whose ack it lost.
  EXPECT_EQ(v.open(f1, kSurface, kWall + 1.5, &out), VerifyResult::kRepeat);
  // A resend is sealed again with a fresh counter and opens (running a command twice is
  // prevented one level up, by sequence number).
  const Bytes f2 = *s.seal(body, kWall + 2);
  EXPECT_EQ(v.open(f2, kSurface, kWall + 2, &out), VerifyResult::kAccepted);
  EXPECT_EQ(v.open(f1, kSurface, kWall + 2, &out), VerifyResult::kReplayed);  // older
  // Forged: another key; any byte of body, counter or tag changed; sealed for another
  // receiver; the same key but claiming another sender (the tag covers both addresses).
  FrameSealer mallory(Bytes(32, 0x43), kSurface, kVehicle);
  EXPECT_EQ(v.open(*mallory.seal(body, kWall + 3), kSurface, kWall + 3, &out),
            VerifyResult::kForged);
  const Bytes f3 = *s.seal(body, kWall + 3);
  for (std::size_t i = 0; i < f3.size(); ++i) {
    Bytes m = f3;
    m[i] ^= 0x10;
    EXPECT_EQ(v.open(m, kSurface, kWall + 3, &out), VerifyResult::kForged) << i;
  }
  FrameSealer other_receiver(kKey, kSurface, 7);
  EXPECT_EQ(v.open(*other_receiver.seal(body, kWall + 3), kSurface, kWall + 3, &out),
            VerifyResult::kForged);
  FrameSealer reflected(kKey, kVehicle, kSurface);  // the vehicle's own frame sent back
  EXPECT_EQ(v.open(*reflected.seal(body, kWall + 3), kSurface, kWall + 3, &out),
            VerifyResult::kForged);
  // The modem says the frame came from another address: refused before the tag.
  EXPECT_EQ(v.open(f3, 9, kWall + 3, &out), VerifyResult::kForeignSource);
  EXPECT_EQ(v.open(f3, kSurface, kWall + 3, &out), VerifyResult::kAccepted);
  // Stale: sealed long before the receiver's clock, or too far in its future (a frame stamped
  // 20 days ahead never opens, so it cannot push the counter out of reach of genuine ones).
  FrameSealer early(kKey, kSurface, kVehicle);
  const Bytes f4 = *early.seal(body, kWall + 10);
  EXPECT_EQ(v.open(f4, kSurface, kWall + 100, &out), VerifyResult::kStale);
  FrameSealer ahead(kKey, kSurface, kVehicle);
  EXPECT_EQ(v.open(*ahead.seal(body, kWall + 20 * 86400.0), kSurface, kWall + 5, &out),
            VerifyResult::kStale);
  EXPECT_EQ(v.open(*s.seal(body, kWall + 6), kSurface, kWall + 6, &out), VerifyResult::kAccepted);
  // An older counter after a newer one is a replay even if never seen.
  FrameSealer behind(kKey, kSurface, kVehicle);
  EXPECT_EQ(v.open(*behind.seal(body, kWall + 5), kSurface, kWall + 6, &out),
            VerifyResult::kReplayed);
  EXPECT_EQ(v.open(Bytes(kSealBytes, 0x31), kSurface, kWall + 6, &out), VerifyResult::kMalformed);
  const auto& c = v.counts();
  EXPECT_EQ(c.accepted, 4u);
  EXPECT_EQ(c.repeats, 1u);
  EXPECT_EQ(c.replayed, 2u);
  EXPECT_EQ(c.forged, 1u + f3.size() + 2u);
  EXPECT_EQ(c.foreign, 1u);
  EXPECT_EQ(c.stale, 2u);
  EXPECT_EQ(c.malformed, 1u);
  EXPECT_EQ(refused(c), 2u + 1u + f3.size() + 2u + 1u + 2u + 1u);
  const std::string d = describe(c);
  EXPECT_EQ(d.find("4 accepted (and 1 modem repeats); refused: 1 malformed, 1 from a foreign "
                   "address, "),
            0u)
      << d;
  EXPECT_NE(d.find("2 stale"), std::string::npos) << d;
}

// Counters grow with the wall clock, and by one per frame when it stands still or steps back;
// the reservation is written once per reserve_s of sending, and a sealer restarted from it
// never seals a counter it sealed before, even with a clock set back by a day.
TEST(AcousticAuth, SealerReservationIsWrittenOncePerMinuteAndARestartNeverReusesACounter) {
  FrameSealer s(kKey, kSurface, kVehicle, 0, 60);
  std::vector<std::uint64_t> used;
  int writes = 0;
  std::optional<std::uint64_t> persisted;
  for (int i = 0; i < 600; ++i) {  // one frame a second for 10 minutes, the clock stalls twice
    double wall = kWall + i;
    if (i >= 200 && i < 220)
      wall = kWall + 200;  // stands still
    if (i >= 400 && i < 410)
      wall = kWall - 3600;  // steps back by an hour
    std::optional<std::uint64_t> persist;
    const Bytes f = *s.seal(Bytes{0x11}, wall, &persist);
    used.push_back(counter_of(f));
    if (persist) {
      ++writes;
      persisted = persist;
    }
    ASSERT_TRUE(persisted);
    EXPECT_LT(used.back(), *persisted);  // every counter is below what is on the disk
    if (used.size() > 1) {
      EXPECT_GT(used.back(), used[used.size() - 2]) << i;
    }
  }
  EXPECT_GE(writes, 9);
  EXPECT_LE(writes, 11);
  // Restarted from the file, with the clock a day behind: above everything sealed before.
  FrameSealer restarted(kKey, kSurface, kVehicle, *persisted, 60);
  const Bytes f = *restarted.seal(Bytes{0x11}, kWall - 86400);
  EXPECT_GT(counter_of(f), *std::max_element(used.begin(), used.end()));
  // And with a good clock it follows the clock again.
  FrameSealer restarted_ok(kKey, kSurface, kVehicle, *persisted, 60);
  EXPECT_EQ(counter_of(*restarted_ok.seal(Bytes{0x11}, kWall + 7200)),
            static_cast<std::uint64_t>((kWall + 7200) * 1000));
}

TEST(AcousticAuth, RestoredCounterKeepsOldFramesReplayedAfterARestart) {
  config::AcousticAuthConfig cfg;
  FrameSealer s(kKey, kSurface, kVehicle);
  const Bytes old_frame = *s.seal(Bytes{0x31, 0x01}, kWall);
  const Bytes newer = *s.seal(Bytes{0x31, 0x02}, kWall + 1);
  FrameOpener before(cfg, kKey, kSurface, kVehicle);
  ASSERT_EQ(before.open(old_frame, kSurface, kWall + 2, nullptr), VerifyResult::kAccepted);
  ASSERT_EQ(before.open(newer, kSurface, kWall + 2, nullptr), VerifyResult::kAccepted);
  // A fresh opener takes the recorded frame again within max_age_s; a restored one does not.
  FrameOpener fresh(cfg, kKey, kSurface, kVehicle);
  EXPECT_EQ(fresh.open(old_frame, kSurface, kWall + 100, nullptr), VerifyResult::kAccepted);
  FrameOpener restored(cfg, kKey, kSurface, kVehicle, before.last_counter());
  EXPECT_EQ(restored.open(old_frame, kSurface, kWall + 100, nullptr), VerifyResult::kReplayed);
  // The last frame accepted before the restart: dropped as a repeat, not run again.
  EXPECT_EQ(restored.open(newer, kSurface, kWall + 100, nullptr), VerifyResult::kRepeat);
  EXPECT_EQ(restored.open(*s.seal(Bytes{0x31, 0x03}, kWall + 100), kSurface, kWall + 100, nullptr),
            VerifyResult::kAccepted);
  // And however long the vehicle was off, a recording older than max_age_s is stale.
  FrameOpener much_later(cfg, kKey, kSurface, kVehicle);
  EXPECT_EQ(much_later.open(old_frame, kSurface, kWall + 19.4 * 86400, nullptr),
            VerifyResult::kStale);
}

TEST(AcousticAuth, SealerAndOpenerConfigIsValidated) {
  config::AcousticAuthConfig cfg;
  EXPECT_THROW(FrameOpener(cfg, Bytes(8, 1), kSurface, kVehicle), std::invalid_argument);
  EXPECT_THROW(FrameOpener(cfg, kKey, 255, kVehicle), std::invalid_argument);
  config::AcousticAuthConfig short_age;
  short_age.set_max_age_s(30);  // below the 60 s reservation
  EXPECT_THROW(FrameOpener(short_age, kKey, kSurface, kVehicle), std::invalid_argument);
  EXPECT_THROW(FrameSealer(Bytes(4, 1), kSurface, kVehicle), std::invalid_argument);
  EXPECT_THROW(FrameSealer(kKey, kSurface, 300), std::invalid_argument);
  EXPECT_THROW(FrameSealer(kKey, kSurface, kVehicle, 0, 0.5), std::invalid_argument);
  try {
    FrameSealer(kKey, 999, kVehicle);
    ADD_FAILURE() << "address 999 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("999"), std::string::npos) << e.what();
  }
}

TEST(AcousticAuth, KeyFileLoaderRefusesGroupOrOtherAccess) {
  const std::string path = temp_path("key");
  {
    std::ofstream out(path);
    out << "00112233445566778899aabbccddeeff\n0011223344556677\n";
  }
  ASSERT_EQ(::chmod(path.c_str(), 0644), 0);
  try {
    load_key_file(path);
    ADD_FAILURE() << "a 0644 key file was accepted";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    EXPECT_NE(msg.find("0644"), std::string::npos) << msg;
  }
  ASSERT_EQ(::chmod(path.c_str(), 0640), 0);
  EXPECT_THROW(load_key_file(path), std::runtime_error);
  ASSERT_EQ(::chmod(path.c_str(), 0600), 0);
  const Bytes key = load_key_file(path);
  ASSERT_EQ(key.size(), 24u);
  EXPECT_EQ(key[0], 0x00);
  EXPECT_EQ(key[15], 0xff);
  EXPECT_EQ(key[23], 0x77);
  ASSERT_EQ(::chmod(path.c_str(), 0400), 0);
  EXPECT_EQ(load_key_file(path), key);
  {
    ASSERT_EQ(::chmod(path.c_str(), 0600), 0);
    std::ofstream out(path);
    out << "0011zz";
  }
  EXPECT_THROW(load_key_file(path), std::runtime_error);
  {
    std::ofstream out(path);
    out << "0011";  // too short
  }
  EXPECT_THROW(load_key_file(path), std::runtime_error);
  std::filesystem::remove(path);
  EXPECT_THROW(load_key_file(path), std::runtime_error);
}
