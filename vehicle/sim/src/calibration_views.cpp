#include "triton/sim/calibration_views.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "triton/board.hpp"
#include "triton/geometry.hpp"
#include "triton/sim/geometry.hpp"
#include "triton/sim/simulator.hpp"

namespace triton::sim {
namespace {

// The camera sits mid-water looking north (x_C east, y_C down, z_C north): what is behind the
// board is open water and, far below, the seabed.
Pose camera_in_water(const triton::config::SimConfig& cfg) {
  Pose T = Pose::Identity();
  T.linear() << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  T.translation() = Vec3(0, 0, 0.5 * cfg.seabed_depth_m());
  return T;
}

Environment environment_of(const triton::config::SimConfig& cfg) {
  Environment env;
  env.seabed_depth_m = cfg.seabed_depth_m();
  env.tank_length_m = cfg.tank_length_m();
  env.tank_width_m = cfg.tank_width_m();
  env.seabed = Texture::make(make_seabed_texture(cfg.seabed_texture(), 512, 77));
  return env;
}

void check(const triton::config::CalibrationViewsConfig& v) {
  if (!(v.max_range_m() >= v.min_range_m())) {
    throw std::invalid_argument("calibration views: max_range_m " +
                                std::to_string(v.max_range_m()) + " is below min_range_m " +
                                std::to_string(v.min_range_m()));
  }
  if (v.blurred_views() > v.views()) {
    throw std::invalid_argument("calibration views: blurred_views " +
                                std::to_string(v.blurred_views()) + " is more than views " +
                                std::to_string(v.views()));
  }
}

// The printed board as a texture, and the quad it is printed on in G (with its white margin).
struct PrintedBoard {
  triton::board::Board board;
  std::shared_ptr<const Texture> tex;
  std::array<Vec3, 4> corners_g;  // TL, TR, BR, BL of the printed sheet, m
};

PrintedBoard print(const triton::config::CalibrationBoard& cfg) {
  triton::board::Board b(cfg);
  const int sx = static_cast<int>(cfg.squares_x()), sy = static_cast<int>(cfg.squares_y());
  const int px = std::max(16, std::min(64, 2048 / (std::max(sx, sy) + 1)));
  cv::Mat grey = b.draw(px, 0.5), bgr;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  const double m = 0.5 * b.square_m();
  const double w = b.width_m(), h = b.height_m();
  return {b,
          Texture::make(bgr),
          {Vec3(-m, -m, 0), Vec3(w + m, -m, 0), Vec3(w + m, h + m, 0), Vec3(-m, h + m, 0)}};
}

// A pose of the board in front of a camera: its centre through a pixel within max_offset of the
// image's half-size, at a range along the axis, tilted about an axis in its plane, turned in it.
Pose held_pose(const CameraModel& cam, const triton::board::Board& b,
               const triton::config::CalibrationViewsConfig& v, const Vec3& shift_c,
               std::mt19937_64* rng) {
  std::uniform_real_distribution<double> u(0, 1), s(-1, 1);
  const double r = v.min_range_m() + (v.max_range_m() - v.min_range_m()) * u(*rng);
  const double px = cam.K(0, 2) + s(*rng) * v.max_offset() * 0.5 * cam.size.width;
  const double py = cam.K(1, 2) + s(*rng) * v.max_offset() * 0.5 * cam.size.height;
  const Vec3 ray((px - cam.K(0, 2)) / cam.K(0, 0), (py - cam.K(1, 2)) / cam.K(1, 1), 1);
  const Vec3 centre_c = ray * r + shift_c;
  const double tilt = v.max_tilt_rad() * std::sqrt(u(*rng));
  const double phi = 2 * M_PI * u(*rng);
  const double psi = 0.4 * s(*rng);
  Pose T = Pose::Identity();
  T.linear() = (Eigen::AngleAxisd(tilt, Vec3(std::cos(phi), std::sin(phi), 0)) *
                Eigen::AngleAxisd(psi, Vec3::UnitZ()))
                   .toRotationMatrix();
  T.translation() = centre_c - T.linear() * Vec3(0.5 * b.width_m(), 0.5 * b.height_m(), 0);
  return T;
}

std::vector<Primitive> board_scene(const PrintedBoard& pb, const Pose& T_w_g) {
  Primitive q;
  q.kind = Primitive::kQuad;
  for (const auto& c : pb.corners_g)
    q.p_w.push_back(T_w_g * c);
  q.tex = pb.tex;
  q.two_sided = true;
  return {q};
}

// A diver who moved: a line blur of `len_px` in a random direction.
void motion_blur(cv::Mat* img, double len_px, std::mt19937_64* rng) {
  const int n = std::max(3, static_cast<int>(std::lround(len_px)) | 1);
  const double a = std::uniform_real_distribution<double>(0, M_PI)(*rng);
  cv::Mat k = cv::Mat::zeros(n, n, CV_32F);
  const double c = 0.5 * (n - 1);
  cv::line(k, cv::Point2d(c - c * std::cos(a), c - c * std::sin(a)),
           cv::Point2d(c + c * std::cos(a), c + c * std::sin(a)), cv::Scalar(1), 1, cv::LINE_AA);
  k /= cv::sum(k)[0];
  cv::filter2D(*img, *img, -1, k);
}

// Which views are blurred: spread over the sequence.
bool is_blurred(uint32_t i, const triton::config::CalibrationViewsConfig& v) {
  if (v.blurred_views() == 0)
    return false;
  const uint32_t every = v.views() / v.blurred_views();
  return (i + 1) % every == 0 && (i + 1) / every <= v.blurred_views();
}

}  // namespace

DrawnWorld in_water_of(const DrawnWorld& world, const triton::config::SimConfig& place) {
  DrawnWorld w = world;
  *w.cfg.mutable_water() = place.water();
  w.cfg.set_seabed_depth_m(place.seabed_depth_m());
  w.cfg.set_tank_length_m(place.tank_length_m());
  w.cfg.set_tank_width_m(place.tank_width_m());
  w.cfg.set_seabed_texture(place.seabed_texture());
  return w;
}

std::vector<BoardShot> render_front_board_views(const DrawnWorld& world,
                                                const triton::config::CalibrationBoard& board,
                                                const triton::config::CalibrationViewsConfig& views,
                                                uint64_t seed) {
  check(views);
  const auto& cfg = world.cfg;
  const PrintedBoard pb = print(board);
  Renderer cam(
      world.assets.front,
      render_style(cfg, cfg.front_camera(), to_pose(cfg.front_camera().pose_b()), "front_camera"),
      seed);
  const Environment env = environment_of(cfg);
  const Pose T_w_c = camera_in_water(cfg);
  std::mt19937_64 rng(seed ^ 0x9e3779b97f4a7c15ULL);
  std::vector<BoardShot> out;
  for (uint32_t i = 0; i < views.views(); ++i) {
    BoardShot s;
    s.T_c_g = held_pose(world.assets.front, pb.board, views, Vec3::Zero(), &rng);
    s.image = cam.render(board_scene(pb, T_w_c * s.T_c_g), env, T_w_c, 2.0 * i);
    s.blurred = is_blurred(i, views);
    if (s.blurred)
      motion_blur(&s.image, views.blur_px(), &rng);
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<BoardShot> render_stereo_board_views(
    const DrawnWorld& world, const triton::config::CalibrationBoard& board,
    const triton::config::CalibrationViewsConfig& views, uint64_t seed) {
  check(views);
  const auto& cfg = world.cfg;
  const PrintedBoard pb = print(board);
  const auto& st = world.assets.stereo;
  const Pose T_b_l = to_pose(cfg.stereo_camera().pose_b());
  Renderer left(st.left, render_style(cfg, cfg.stereo_camera(), T_b_l, "stereo_camera"), seed);
  Renderer right(st.right,
                 render_style(cfg, cfg.stereo_camera(), T_b_l * st.T_l_r, "stereo_camera"),
                 seed + 1);
  right.share_snow_of(&left);
  const Environment env = environment_of(cfg);
  const Pose T_w_l = camera_in_water(cfg);
  std::mt19937_64 rng(seed ^ 0x5851f42d4c957f2dULL);
  // The board is held in front of the pair's middle, so both cameras see it.
  const Vec3 mid = 0.5 * st.T_l_r.translation();
  std::vector<BoardShot> out;
  for (uint32_t i = 0; i < views.views(); ++i) {
    BoardShot s;
    s.T_c_g = held_pose(st.left, pb.board, views, mid, &rng);
    const auto scene = board_scene(pb, T_w_l * s.T_c_g);
    s.image = left.render(scene, env, T_w_l, 2.0 * i);
    s.right = right.render(scene, env, T_w_l * st.T_l_r, 2.0 * i);
    s.blurred = is_blurred(i, views);
    if (s.blurred) {
      std::mt19937_64 same = rng;
      motion_blur(&s.image, views.blur_px(), &rng);
      motion_blur(&s.right, views.blur_px(), &same);
    }
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<BoardShot> render_jig_views(const DrawnWorld& world,
                                        const triton::config::CalibrationBoard& board,
                                        const triton::config::CalibrationJig& jig, uint64_t seed) {
  const auto& cfg = world.cfg;
  const PrintedBoard pb = print(board);
  const Pose T_b_c = to_pose(cfg.front_camera().pose_b());
  Renderer cam(world.assets.front, render_style(cfg, cfg.front_camera(), T_b_c, "front_camera"),
               seed);
  const Environment env = environment_of(cfg);
  const Pose T_w_c = camera_in_water(cfg);
  std::vector<BoardShot> out;
  for (int i = 0; i < jig.board_b_size(); ++i) {
    const auto& p = jig.board_b(i);
    Pose T_b_g = Pose::Identity();
    T_b_g.linear() = triton::geometry::rot_zyx(p.roll_rad(), p.pitch_rad(), p.yaw_rad());
    T_b_g.translation() = Vec3(p.x_m(), p.y_m(), p.z_m());
    BoardShot s;
    s.T_c_g = T_b_c.inverse() * T_b_g;
    s.image = cam.render(board_scene(pb, T_w_c * s.T_c_g), env, T_w_c, 2.0 * i);
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace triton::sim
