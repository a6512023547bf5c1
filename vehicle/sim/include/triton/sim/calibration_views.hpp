// The calibration scenario: a board held in front of the vehicle's cameras at the poses a diver
// (or the arm) would hold it, rendered through a world's true cameras and water, for the
// calibration tools to measure what the vehicle should believe. No I/O.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "triton/config/calibration.pb.h"
#include "triton/sim/as_built.hpp"
#include "triton/sim/camera.hpp"

namespace triton::sim {

struct BoardShot {
  cv::Mat image;                  // BGR8, the front camera or the left of the pair
  cv::Mat right;                  // BGR8, the right of the pair (stereo only)
  Pose T_c_g = Pose::Identity();  // the board in the (left) camera, truth
  bool blurred = false;           // moved during the exposure (the tools must reject it)
};

// The world seen in another scenario's water and basin (the calibration tank): the cameras,
// mounts and vehicle stay the world's; the water, seabed and tank walls are `place`'s.
DrawnWorld in_water_of(const DrawnWorld& world, const triton::config::SimConfig& place);

// Views of `board` in front of the world's front camera / stereo pair. Deterministic
// for a world, config and seed. Throws std::invalid_argument on a board or range that cannot be.
std::vector<BoardShot> render_front_board_views(const DrawnWorld& world,
                                                const triton::config::CalibrationBoard& board,
                                                const triton::config::CalibrationViewsConfig& views,
                                                uint64_t seed);
std::vector<BoardShot> render_stereo_board_views(
    const DrawnWorld& world, const triton::config::CalibrationBoard& board,
    const triton::config::CalibrationViewsConfig& views, uint64_t seed);

// The front board held by the mounting jig at each of its surveyed poses in B (one view per
// pose, in order), seen through the world's true front camera on its true mount.
std::vector<BoardShot> render_jig_views(const DrawnWorld& world,
                                        const triton::config::CalibrationBoard& board,
                                        const triton::config::CalibrationJig& jig, uint64_t seed);

}  // namespace triton::sim
