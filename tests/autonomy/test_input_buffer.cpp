// The vehicle node's inputs between two updates (InputBuffer): a stalled update holds at most
// the budget, the newest kept and the oldest dropped and counted.
#include <gtest/gtest.h>

#include "triton/autonomy/input_buffer.hpp"

namespace triton::autonomy {
namespace {

hw::CameraImage frame(double stamp_s, common::CameraId cam, std::size_t bytes) {
  hw::CameraImage m;
  m.mutable_header()->set_stamp_s(stamp_s);
  m.set_camera_id(cam);
  m.set_data(std::string(bytes, '\x7f'));
  return m;
}

// 100 s of a stalled update at 10 Hz on three cameras of 640x480x3: 2.8 GB had the node kept
// them all; held: the last 64 MiB, the newest frame of each camera among them.
TEST(InputBuffer, AStalledUpdateHoldsTheNewestFramesWithinTheBudget) {
  InputBuffer b({std::size_t{64} << 20, 4096});
  const std::size_t bytes = 640 * 480 * 3;
  for (int i = 0; i < 1000; ++i) {
    for (auto cam : {common::CAMERA_FRONT, common::CAMERA_STEREO_LEFT, common::CAMERA_STEREO_RIGHT})
      b.add(frame(0.1 * i, cam, bytes));
    ASSERT_LE(b.image_bytes(), std::size_t{64} << 20);
  }
  const std::size_t held = (std::size_t{64} << 20) / bytes;  // 72
  EXPECT_EQ(b.dropped_images(), 3000 - held);
  const Inputs in = b.take();
  ASSERT_EQ(in.images.size(), held);
  EXPECT_DOUBLE_EQ(in.images.back().header().stamp_s(), 99.9);
  EXPECT_LT(in.images.front().header().stamp_s(), in.images.back().header().stamp_s());
  EXPECT_EQ(b.image_bytes(), 0u);
  EXPECT_TRUE(b.take().images.empty());
  // A frame larger than the whole budget never enters.
  b.add(frame(200, common::CAMERA_FRONT, (std::size_t{64} << 20) + 1));
  EXPECT_TRUE(b.take().images.empty());
  EXPECT_EQ(b.dropped_images(), 3000 - held + 1);
}

TEST(InputBuffer, SamplesAreBoundedPerStreamAndCommandsNever) {
  InputBuffer b({1 << 20, 16});
  for (int i = 0; i < 100; ++i) {
    hw::AhrsAttitude a;
    a.mutable_header()->set_stamp_s(i);
    b.add(a);
    b.unbounded().commands.emplace_back();
  }
  hw::Depth d;
  b.add(d);
  EXPECT_EQ(b.dropped_samples(), 84u);
  const Inputs in = b.take();
  ASSERT_EQ(in.ahrs.size(), 16u);
  EXPECT_DOUBLE_EQ(in.ahrs.front().header().stamp_s(), 84);
  EXPECT_EQ(in.depth.size(), 1u);
  EXPECT_EQ(in.commands.size(), 100u);
  EXPECT_THROW(InputBuffer({0, 16}), std::invalid_argument);
  EXPECT_THROW(InputBuffer({1, 0}), std::invalid_argument);
}

}  // namespace
}  // namespace triton::autonomy
