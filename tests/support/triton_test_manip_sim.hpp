// Shared helpers of the manipulation-perception tests on simulator frames:
// place the vehicle docked, the true valve / marker / handle poses in the
// stereo left camera, truth masks of the red markers. Tests only (ground truth).
#pragma once

#include <opencv2/imgproc.hpp>
#include <string>

#include "triton/sim/assets.hpp"
#include "triton/sim/simulator.hpp"
#include "triton_test_paths.hpp"

namespace triton::perception::testing {

namespace ts = triton::sim;

inline triton::config::SimConfig scenario(const std::string& name) {
  return ts::load_scenario(triton::test::source_dir() + "/config/scenarios/" + name + ".pbtxt");
}

// Put the vehicle at the docked pose, moved by (dx, dy, dz) in P and dyaw.
inline void place_docked(ts::Simulator& sim, double dx = 0, double dy = 0, double dz = 0,
                         double dyaw = 0) {
  ts::Pose T = sim.panel().T_p_b_dock();
  T.translation() += ts::Vec3(dx, dy, dz);
  T.linear() = T.linear() * Eigen::AngleAxisd(dyaw, ts::Vec3::UnitZ()).toRotationMatrix();
  const ts::Pose W = sim.T_w_p() * T;
  sim.body().p_w = W.translation();
  sim.body().q_w_b = Eigen::Quaterniond(W.linear());
  sim.body().v_b.setZero();
  sim.body().w_b.setZero();
}

// The valve frame V in P (origin at the T cross, x along the stem, y along the crossbar).
inline ts::Pose T_p_v(const ts::Simulator& sim) {
  ts::Pose T = ts::Pose::Identity();
  T.translation() = sim.valve().cross_p();
  T.linear() = Eigen::AngleAxisd(sim.valve().angle_rad(), ts::Vec3::UnitZ()).toRotationMatrix();
  return T;
}

inline ts::Pose T_c_p(const ts::Simulator& sim) {
  return sim.T_w_stereo_left().inverse() * sim.T_w_p();
}

// Connector marker M in P (x right = -y_P, y up = -x_P, z out of the shelf = -z_P).
inline ts::Pose T_p_m(const ts::Simulator& sim) {
  const auto& hs = sim.hotstab().config();
  ts::Pose T = ts::Pose::Identity();
  T.linear() << 0, -1, 0, -1, 0, 0, 0, 0, -1;
  // The shelf top the renderer draws the marker on.
  T.translation() = ts::Vec3(hs.marker_p_m().x(), hs.marker_p_m().y(),
                             sim.hotstab().socket_top_p().z() + hs.handle_height_m() - 0.001);
  return T;
}

// Hot-stab handle H in P (origin at the grasp point, axes of P: z_H into the socket).
inline ts::Pose T_p_h(const ts::Simulator& sim) {
  ts::Pose T = ts::Pose::Identity();
  T.translation() = sim.hotstab().handle_p();
  return T;
}

// Truth mask of the three red marker discs in one stereo image.
inline cv::Mat marker_mask(ts::Simulator& sim, const triton::sim::StereoModel& stereo, bool right) {
  ts::Pose T_w_c = sim.T_w_stereo_left();
  if (right) {
    T_w_c = T_w_c * stereo.T_l_r;
  }
  const ts::Pose T_c_p_ = T_w_c.inverse() * sim.T_w_p();
  const auto& K = right ? stereo.right.K : stereo.left.K;
  cv::Mat mask = cv::Mat::zeros(480, 640, CV_8U);
  const double r = sim.valve().config().marker_radius_m();
  for (const auto& e : sim.valve().ends_p()) {
    std::vector<cv::Point> poly;
    for (int i = 0; i < 24; ++i) {
      const double t = 2 * M_PI * i / 24;
      const ts::Vec3 p =
          T_c_p_ * (e - ts::Vec3(0, 0, 0.011) + 0.8 * r * ts::Vec3(std::cos(t), std::sin(t), 0));
      poly.emplace_back(static_cast<int>(std::lround(K(0, 0) * p.x() / p.z() + K(0, 2))),
                        static_cast<int>(std::lround(K(1, 1) * p.y() / p.z() + K(1, 2))));
    }
    cv::fillConvexPoly(mask, poly, 255);
  }
  return mask;
}

}  // namespace triton::perception::testing
