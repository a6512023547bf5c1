// Manipulation's detection reports (tlm.detection, ManipOutputs::detections) on the simulator's
// docked stereo frames (the vehicle pinned on the seat), against the simulator's ground truth:
// the valve's blob centroids and its frame drawn in both images, the connector marker's corners.
#include <iostream>

#include "manip_rig.hpp"
#include "triton/perception/valve_detector.hpp"
#include "triton_test_paths.hpp"

namespace triton::autonomy {
namespace {
using testing::ManipRig;
using triton::telemetry::DetectionReport;

cv::Point2d px(const common::Pixel& p) {
  return {p.u_px(), p.v_px()};
}

Eigen::Isometry3d pose(const common::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(p.p_m().x(), p.p_m().y(), p.p_m().z());
  T.linear() = Eigen::Quaterniond(p.q().w(), p.q().x(), p.q().y(), p.q().z()).toRotationMatrix();
  return T;
}

std::vector<const DetectionReport*> of(const ManipOutputs& o, telemetry::DetectionTarget t,
                                       common::CameraId cam) {
  std::vector<const DetectionReport*> v;
  for (const auto& d : o.detections)
    if (d.target() == t && d.camera_id() == cam)
      v.push_back(&d);
  return v;
}

bool has_pair(const ManipInputs& in) {
  double l = -1, r = -2;
  for (const auto& im : in.images) {
    if (im.camera_id() == common::CAMERA_STEREO_LEFT)
      l = im.header().stamp_s();
    if (im.camera_id() == common::CAMERA_STEREO_RIGHT)
      r = im.header().stamp_s();
  }
  return std::abs(l - r) < 1e-6;
}

double stereo_stamp(const ManipInputs& in, common::CameraId cam) {
  for (const auto& im : in.images)
    if (im.camera_id() == cam)
      return im.header().stamp_s();
  return -1;
}

TEST(ManipulationReports, ValveAndConnectorReportsMatchTheSimulatorTruthInBothCameras) {
  ManipRig r(3);
  r.pin_on_seat = true;
  const auto assets = triton::sim::load_assets(r.scfg, triton::test::source_dir());
  const perception::ValveDetector vdet(r.mc.valve, r.mc.valve_histogram, r.mc.stereo);
  r.step();  // first frames
  r.m.start(r.sim.time_s());
  int pairs = 0, valve_found = 0, connector_found = 0;
  double worst_blob_px = 0, worst_origin_px = 0, worst_blob_right_px = 0, worst_origin_right_px = 0;
  while (r.m.stage() == ManipStage::kDetect && r.sim.time_s() < 20) {
    const bool pair = has_pair(r.in);
    const double stamp = stereo_stamp(r.in, common::CAMERA_STEREO_LEFT);
    // The truth at the exposure (the vehicle is pinned: the pose does not change in between).
    const triton::sim::Pose T_cl_p = r.sim.T_w_stereo_left().inverse() * r.sim.T_w_p();
    const triton::sim::Pose T_cr_p = assets.stereo.T_l_r.inverse() * T_cl_p;
    Eigen::Isometry3d T_p_v = Eigen::Isometry3d::Identity();
    T_p_v.translation() = r.sim.valve().cross_p();
    T_p_v.linear() =
        Eigen::AngleAxisd(r.sim.valve().angle_rad(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const auto model = vdet.model_points();
    const std::vector<Eigen::Vector3d> marks_v = {model[0], model[1], model[2]};
    const auto truth_l = perception::project(r.mc.stereo.left, T_cl_p * T_p_v, marks_v);
    const auto truth_r = perception::project(r.mc.stereo.right, T_cr_p * T_p_v, marks_v);
    const auto origin_l = perception::project(r.mc.stereo.left, T_cl_p * T_p_v, {{0, 0, 0}})[0];
    const auto origin_r = perception::project(r.mc.stereo.right, T_cr_p * T_p_v, {{0, 0, 0}})[0];

    const ManipOutputs& o = r.step();
    const auto vl = of(o, telemetry::DETECTION_TARGET_VALVE, common::CAMERA_STEREO_LEFT);
    const auto vr = of(o, telemetry::DETECTION_TARGET_VALVE, common::CAMERA_STEREO_RIGHT);
    if (!pair) {  // no stereo pair processed: no valve report
      EXPECT_TRUE(vl.empty() && vr.empty());
      continue;
    }
    ++pairs;
    ASSERT_EQ(vl.size(), 1u);
    const DetectionReport& L = *vl[0];
    EXPECT_EQ(L.header().stamp_s(), stamp);
    EXPECT_EQ(L.header().frame_id(), "C_left");
    EXPECT_GT(L.time_ms(), 0.0);
    if (!L.found()) {
      EXPECT_TRUE(vr.empty()) << "one not-found report per pair";
      EXPECT_FALSE(L.detail().empty());
      continue;
    }
    ++valve_found;
    ASSERT_EQ(vr.size(), 1u);
    const DetectionReport& R = *vr[0];
    EXPECT_EQ(R.header().frame_id(), "C_right");
    EXPECT_EQ(R.header().stamp_s(), stamp);
    EXPECT_EQ(L.detail(), "ok");
    EXPECT_GE(L.inliers(), 3u);
    EXPECT_LT(L.residual(), r.mc.valve.max_residual_m());
    for (const DetectionReport* d : {&L, &R}) {
      const bool left = d == &L;
      ASSERT_EQ(d->outline_px_size(), 3);
      ASSERT_EQ(d->axes_px_size(), 4);
      EXPECT_DOUBLE_EQ(d->axes_length_m(), 0.05);
      const auto& truth = left ? truth_l : truth_r;
      for (int k = 0; k < 3; ++k) {  // bar +y, bar -y, stem: in the detector's labelling
        const double e = cv::norm(px(d->outline_px(k)) - truth[static_cast<size_t>(k)]);
        (left ? worst_blob_px : worst_blob_right_px) =
            std::max(left ? worst_blob_px : worst_blob_right_px, e);
      }
      const double eo = cv::norm(px(d->axes_px(0)) - (left ? origin_l : origin_r));
      (left ? worst_origin_px : worst_origin_right_px) =
          std::max(left ? worst_origin_px : worst_origin_right_px, eo);
    }
    // The right report is the left pose seen from the right camera.
    const Eigen::Isometry3d T_r = perception::T_right_left(r.mc.stereo) * pose(L.t_c_o());
    EXPECT_LT((pose(R.t_c_o()).translation() - T_r.translation()).norm(), 1e-9);
    EXPECT_LT((pose(R.t_c_o()).linear() - T_r.linear()).norm(), 1e-9);
    // Same rows in the rectified pair, positive disparity.
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(L.outline_px(k).v_px(), R.outline_px(k).v_px(), r.mc.valve.max_row_diff_px());
      EXPECT_GT(L.outline_px(k).u_px(), R.outline_px(k).u_px());
    }
    for (const auto* c : of(o, telemetry::DETECTION_TARGET_CONNECTOR, common::CAMERA_STEREO_LEFT)) {
      ++connector_found;
      ASSERT_TRUE(c->found());
      ASSERT_EQ(c->outline_px_size(), 4);
      ASSERT_EQ(c->axes_px_size(), 4);
      cv::Point2d mean(0, 0);
      for (int k = 0; k < 4; ++k)
        mean += 0.25 * px(c->outline_px(k));
      // The marker's origin is its centre: drawn at the corners' centre.
      EXPECT_LT(cv::norm(px(c->axes_px(0)) - mean), 1.0);
      EXPECT_LT(c->residual(), 1.0);
      EXPECT_GT(pose(c->t_c_o()).translation().z(), 0.1);
    }
  }
  std::cout << "pairs " << pairs << ", valve found " << valve_found << ", connector "
            << connector_found << "; worst blob error left " << worst_blob_px << " px, right "
            << worst_blob_right_px << " px; axes origin left " << worst_origin_px << " px, right "
            << worst_origin_right_px << " px\n";
  EXPECT_NE(r.m.stage(), ManipStage::kDetect) << "DETECT finished with the reports' detections";
  EXPECT_GE(pairs, r.mc.detect_frames);
  EXPECT_EQ(valve_found, pairs);
  EXPECT_GE(connector_found, r.mc.detect_frames);
  EXPECT_LT(worst_blob_px, 3.0);
  EXPECT_LT(worst_blob_right_px, 3.0);
  EXPECT_LT(worst_origin_px, 3.0);
  EXPECT_LT(worst_origin_right_px, 3.0);

  // Not detecting objects (ARM_INIT): no valve reports even with stereo pairs coming in.
  for (int k = 0; k < 5; ++k) {
    const ManipOutputs& o = r.step();
    for (const auto& d : o.detections)
      EXPECT_NE(d.target(), telemetry::DETECTION_TARGET_VALVE);
  }
  // The gripper marker (ARM_INIT's calibration poses): corners, and the axes drawn at the
  // triangulated centre, which lies on the marker's image centre.
  const DetectionReport* g = nullptr;
  ASSERT_TRUE(r.run_until(
      [&] {
        const auto v =
            of(r.last, telemetry::DETECTION_TARGET_GRIPPER_MARKER, common::CAMERA_STEREO_LEFT);
        g = v.empty() ? nullptr : v[0];
        return g != nullptr && g->detail().find("triangulated") != std::string::npos;
      },
      60.0))
      << r.log;
  ASSERT_EQ(g->outline_px_size(), 4);
  ASSERT_EQ(g->axes_px_size(), 4);
  cv::Point2d mean(0, 0);
  for (int k = 0; k < 4; ++k)
    mean += 0.25 * px(g->outline_px(k));
  EXPECT_LT(cv::norm(px(g->axes_px(0)) - mean), 3.0);
  EXPECT_GT(g->time_ms(), 0.0);
  std::cout << "gripper marker: axes origin " << cv::norm(px(g->axes_px(0)) - mean)
            << " px from the corners' centre\n";
  // No frames in an update: no reports at all.
  EXPECT_TRUE(r.m.update(ManipInputs(), r.sim.time_s()).detections.empty());
}

// A stereo pair without the valve: one not-found report (left) with the detector's reason.
// DETECT re-estimates the stereo pair's disparity offset from the valve's known marker
// spacings and plans with the corrected pair: believed with the right principal point 1.5 px
// off (ranges ~1.4 % wrong, ~8 mm at the valve), the vehicle finds the offset and its
// handle estimate is as good as with the right calibration; with the right one it finds
// (almost) nothing to correct. The truth (the handle in the camera) only scores the result.
TEST(ManipulationReports, DetectReEstimatesTheStereoDisparityOffsetFromTheValve) {
  for (const double off_px : {0.0, 1.5}) {
    ManipRig r(3, [&](ManipulationConfig& c) { c.stereo.right.k(0, 2) += off_px; });
    r.pin_on_seat = true;
    r.step();
    r.m.start(r.sim.time_s());
    ASSERT_TRUE(r.run_until([&] { return r.m.stage() != ManipStage::kDetect; }, 20.0)) << r.log;
    ASSERT_TRUE(r.m.report().disparity_offset_px.has_value()) << r.log;
    const double dd = *r.m.report().disparity_offset_px;
    const auto file = load_manipulation_config(triton::test::source_dir()).stereo;
    const Eigen::Vector3d truth_c =
        (r.sim.T_w_stereo_left().inverse() * r.sim.T_w_p()) * r.sim.hotstab().socket_top_p();
    ASSERT_TRUE(r.m.T_c_h().has_value());
    const double handle_err = (r.m.T_c_h()->translation() - truth_c).norm();
    std::cout << "right cx off by " << off_px << " px: offset " << dd << " px, handle error "
              << handle_err * 1e3 << " mm\n";
    EXPECT_NEAR(dd, off_px, 0.4);
    EXPECT_NEAR(r.m.stereo().right.k(0, 2), file.right.k(0, 2), 0.4);
    EXPECT_LT(handle_err, 0.006);
    EXPECT_NE(r.log.find("stereo disparity offset from the valve's geometry"), std::string::npos);
  }
}

// The panel built off its drawing: the vehicle believes the socket 6 mm along x_P and 4 mm
// along y_P from where it is, relative to both the marker and the valve. DETECT's handle
// estimates from those carry the error; the handle seen directly does not (scored with the
// truth, horizontally in P: the fit keeps the estimate's depth).
// The vehicle's drawing with the socket moved by wrong_p (in P) relative to both the marker
// and the valve.
void move_socket_in_drawing(ManipulationConfig& c, const Eigen::Vector3d& wrong_p) {
  // H has the axes of P; T_m_h's translation is in M.
  auto* v = c.marker.mutable_t_v_h();
  v->set_x_m(v->x_m() + wrong_p.x());
  v->set_y_m(v->y_m() + wrong_p.y());
  v->set_z_m(v->z_m() + wrong_p.z());
  const Eigen::Isometry3d T_m_h = triton::perception::to_isometry(c.marker.t_m_h());
  const Eigen::Vector3d in_m = T_m_h.linear() * wrong_p;
  auto* m = c.marker.mutable_t_m_h();
  m->set_x_m(m->x_m() + in_m.x());
  m->set_y_m(m->y_m() + in_m.y());
  m->set_z_m(m->z_m() + in_m.z());
}

TEST(ManipulationReports, DetectSeesTheHandleWhereTheDrawingIsWrong) {
  ManipRig r(3, [&](ManipulationConfig& c) {
    move_socket_in_drawing(c, Eigen::Vector3d(0.006, -0.004, 0));
  });
  r.pin_on_seat = true;
  r.step();
  r.m.start(r.sim.time_s());
  ASSERT_TRUE(r.run_until([&] { return r.m.stage() != ManipStage::kDetect; }, 20.0)) << r.log;
  const auto& rep = r.m.report();
  ASSERT_TRUE(rep.handle_seen_c.has_value()) << r.log;
  ASSERT_TRUE(rep.handle_valve_c.has_value());
  ASSERT_TRUE(rep.handle_marker_c.has_value());
  const Eigen::Isometry3d T_p_c = r.sim.T_w_p().inverse() * r.sim.T_w_stereo_left();
  const Eigen::Vector3d truth_p = r.sim.hotstab().socket_top_p();
  auto horizontal_mm = [&](const Eigen::Isometry3d& T_c_h) {
    const Eigen::Vector3d e = T_p_c * T_c_h.translation() - truth_p;
    return std::hypot(e.x(), e.y()) * 1e3;
  };
  const double seen = horizontal_mm(*rep.handle_seen_c), valve = horizontal_mm(*rep.handle_valve_c),
               marker = horizontal_mm(*rep.handle_marker_c);
  std::cout << "handle off the truth horizontally: seen " << seen << " mm, from the valve " << valve
            << " mm, from the marker " << marker << " mm\n";
  EXPECT_LT(seen, 1.5);
  EXPECT_GT(valve, 4.5);
  EXPECT_GT(marker, 4.5);
  EXPECT_NE(r.log.find("handle seen directly in 7 frames (7 of 7 fits agree"), std::string::npos)
      << r.log;
}

// The socket drawn 5 mm too deep (along z_P) and the pair believed with the right principal
// point 0 or 1.5 px off: fitted in both images, the handle's depth comes from their
// disparity once DETECT has corrected the pair from the valve's geometry, so the handle seen
// is within 2 mm of the truth in all three axes while the marker's and the valve's estimates
// are 4 mm or more off. Scored with the truth.
TEST(ManipulationReports, DetectSeesTheHandlesDepthInTheCorrectedPair) {
  for (const double off_px : {0.0, 1.5}) {
    ManipRig r(3, [&](ManipulationConfig& c) {
      move_socket_in_drawing(c, Eigen::Vector3d(0, 0, 0.005));
      c.stereo.right.k(0, 2) += off_px;
      c.handle.set_use_right_image(true);
      c.handle.set_depth_search_m(0.008);
    });
    r.pin_on_seat = true;
    r.step();
    r.m.start(r.sim.time_s());
    ASSERT_TRUE(r.run_until([&] { return r.m.stage() != ManipStage::kDetect; }, 20.0)) << r.log;
    const auto& rep = r.m.report();
    ASSERT_TRUE(rep.disparity_offset_px.has_value()) << r.log;
    ASSERT_TRUE(rep.handle_seen_c.has_value()) << r.log;
    ASSERT_TRUE(rep.handle_valve_c.has_value());
    ASSERT_TRUE(rep.handle_marker_c.has_value());
    const Eigen::Isometry3d T_p_c = r.sim.T_w_p().inverse() * r.sim.T_w_stereo_left();
    const Eigen::Vector3d truth_p = r.sim.hotstab().socket_top_p();
    auto err_p = [&](const Eigen::Isometry3d& T_c_h) {
      return Eigen::Vector3d(T_p_c * T_c_h.translation() - truth_p);
    };
    const Eigen::Vector3d seen = err_p(*rep.handle_seen_c), valve = err_p(*rep.handle_valve_c),
                          marker = err_p(*rep.handle_marker_c);
    std::cout << "right cx off by " << off_px << " px (offset found " << *rep.disparity_offset_px
              << " px): handle off the truth, seen " << seen.transpose() * 1e3
              << " mm, from the valve " << valve.transpose() * 1e3 << " mm, from the marker "
              << marker.transpose() * 1e3 << " mm\n";
    EXPECT_LT(seen.norm(), 0.002);
    EXPECT_GT(std::abs(valve.z()), 0.004);
    EXPECT_GT(std::abs(marker.z()), 0.004);
    EXPECT_NE(r.log.find("handle seen directly in"), std::string::npos) << r.log;
  }
}

TEST(ManipulationReports, ValveNotFoundGivesOneReportWithTheDetail) {
  ManipRig r(4);
  r.pin_on_seat = true;
  r.step();
  r.m.start(r.sim.time_s());
  ASSERT_TRUE(r.run_until([&] { return has_pair(r.in); }, 2.0));
  for (auto& im : r.in.images)  // blank both images: nothing to find
    if (im.camera_id() != common::CAMERA_FRONT)
      im.set_data(std::string(im.data().size(), '\0'));
  const ManipOutputs o = r.m.update(r.in, r.sim.time_s());
  const auto vl = of(o, telemetry::DETECTION_TARGET_VALVE, common::CAMERA_STEREO_LEFT);
  ASSERT_EQ(vl.size(), 1u);
  EXPECT_FALSE(vl[0]->found());
  EXPECT_FALSE(vl[0]->detail().empty());
  EXPECT_NE(vl[0]->detail(), "ok");
  EXPECT_EQ(vl[0]->outline_px_size(), 0);
  EXPECT_EQ(vl[0]->axes_px_size(), 0);
  EXPECT_TRUE(of(o, telemetry::DETECTION_TARGET_VALVE, common::CAMERA_STEREO_RIGHT).empty());
  std::cout << "not found: " << vl[0]->detail() << "\n";
}

}  // namespace
}  // namespace triton::autonomy
