// Camera models (OpenCV pinhole + radial/tangential distortion) and the
// renderer: a cheap rasteriser of planar textured quads, flat polygons and
// cylinders, with underwater effects (attenuation, backscatter, lamps and
// vignetting, glare, blur, marine snow, motion blur, gain, sensor noise) and
// frame drops.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "triton/config/sim.pb.h"
#include "triton/sim/geometry.hpp"

namespace triton::sim {

struct CameraModel {
  cv::Matx33d K = cv::Matx33d::eye();
  cv::Vec<double, 5> D = cv::Vec<double, 5>::all(0);  // k1 k2 p1 p2 k3
  cv::Size size{640, 480};
  // Project a point in C (z forward). Returns false if behind the camera.
  // OpenCV pixel convention: the centre of the top-left pixel is (0, 0).
  bool project(const Vec3& p_c, cv::Point2d* uv, bool distort = true) const;
};

struct StereoModel {
  CameraModel left, right;
  Pose T_l_r = Pose::Identity();  // right camera in the left camera frame (from R, T)
};

// Read OpenCV calibration YAMLs. Throw std::runtime_error naming the file and key.
CameraModel read_camera_yaml(const std::string& path);
StereoModel read_stereo_yaml(const std::string& path);

// A texture with a mip pyramid (level 0 = full resolution).
struct Texture {
  std::vector<cv::Mat> levels;
  static std::shared_ptr<Texture> make(const cv::Mat& bgr);
};

// Scene primitives in W.
struct Primitive {
  enum Kind { kQuad, kPolygon, kCylinder };
  Kind kind = kPolygon;
  std::vector<Vec3> p_w;  // quad: 4 corners (tex corners TL, TR, BR, BL); polygon: N; cylinder: 2
  cv::Scalar bgr{128, 128, 128};       // flat colour
  std::shared_ptr<const Texture> tex;  // quad only
  double radius_m = 0;                 // cylinder
  bool two_sided = true;  // false: drawn only when its front (CCW in image) faces the camera
  int group = 0;          // drawn in order of group; far to near inside a group
};

struct Environment {
  double seabed_depth_m = 5;
  double tank_length_m = 0, tank_width_m = 0;
  double surface_z_m = 0;
  std::shared_ptr<const Texture> seabed;  // tiled, seabed_tile_m per texture width
  double seabed_tile_m = 4;
  cv::Scalar wall_bgr{150, 140, 120};
};

// A lamp lighting the view, in the camera frame C.
struct Lamp {
  Vec3 p_c_m = Vec3::Zero();
  Vec3 dir_c = Vec3::UnitZ();   // unit beam axis
  double half_angle_rad = 0.5;  // half-power half-angle
  double intensity_1m = 1;      // on-axis at 1 m, relative to the ambient light
};

struct RenderStyle {
  double attenuation_per_m = 0.1;
  cv::Scalar backscatter_bgr{90, 70, 20};
  double glare_amplitude = 0, glare_frequency_hz = 0.7, glare_depth_scale_m = 4;
  double noise_sigma_dn = 0, blur_sigma_px = 0;
  bool distort = true;
  // Frame drops: probability per frame, mean burst length (frames).
  double drop_probability = 0, drop_burst_mean_frames = 1;
  // Auto-exposure and random gain.
  bool auto_exposure = false;
  double ae_target_dn = 110, ae_time_constant_s = 1, ae_min_gain = 0.5, ae_max_gain = 4;
  double gain_step_rate_hz = 0, gain_step_sigma = 0.1, gain_flicker_sigma = 0;
  // Light cone (no lamps: none) and vignetting (0: none).
  std::vector<Lamp> lamps;
  double lamp_ambient = 1, vignetting = 0;
  // Marine snow (density 0: none).
  double snow_density_per_m3 = 0, snow_diameter_m = 0.002, snow_brightness_dn = 120,
         snow_max_range_m = 3;
  // Motion blur (0: none).
  double exposure_time_s = 0;
};

// The camera's own motion during a frame: velocity over ground and angular rate in C, and the
// water's velocity in W (marine snow drifts with it).
struct CameraMotion {
  Vec3 v_c_mps = Vec3::Zero();
  Vec3 w_c_radps = Vec3::Zero();
  Vec3 water_w_mps = Vec3::Zero();
};

class Renderer {
 public:
  Renderer(const CameraModel& cam, const RenderStyle& style, uint64_t seed);
  // Render the scene seen from camera pose T_w_c at time t_s. BGR8.
  cv::Mat render(const std::vector<Primitive>& scene, const Environment& env, const Pose& T_w_c,
                 double t_s, const CameraMotion& motion = {});
  // Is the frame due now lost (frame drops)? Draws from its own generator, nothing when off.
  bool drop_frame();
  // Draw the marine snow of `leader` (rendered before this one at the same time, e.g. the left
  // camera of a stereo pair) instead of particles of its own: both see the same particles.
  void share_snow_of(const Renderer* leader) { snow_leader_ = leader; }
  const CameraModel& camera() const { return cam_; }
  RenderStyle& style() { return style_; }
  // The gain applied to the last frame (auto-exposure x steps x flicker; 1 when off).
  double gain() const { return last_gain_; }
  // Length of the last frame's motion blur, px (0: none drawn).
  double motion_blur_px() const { return last_blur_px_; }

 private:
  // A drawn primitive's surface for the light cone: a plane in C, or a constant depth.
  struct Plane {
    Vec3 n_c = Vec3::UnitZ();  // normal in C
    double d = 1;              // n . p = d; planar == false: constant depth d, m
    bool planar = true;
  };
  // The image that reaches the sensor (geometry, water, blur, lens), before
  // time-varying glare and sensor noise.
  cv::Mat optical(const std::vector<Primitive>& scene, const Environment& env, const Pose& T_w_c);
  void sensor_effects(cv::Mat* img, const Pose& T_w_c, double t_s);
  void background(const Environment& env, const Pose& T_w_c, const std::vector<cv::Vec3d>& rays,
                  cv::Mat* low, const cv::Size& out_size, cv::Mat* out);
  // Draws into the ideal (pinhole) image; returns the pixels it touched.
  cv::Rect draw(const Primitive& pr, const Pose& T_c_w, cv::Mat* img);
  // True if the primitive, fully in front of the camera, covers the whole image.
  bool covers_frame(const Primitive& pr, const Pose& T_c_w) const;
  // Bounding box in the distorted image of a box of the ideal image.
  cv::Rect distorted_box(const cv::Rect& ideal) const;
  cv::Scalar attenuate(const cv::Scalar& c, double range_m) const;
  // Lamp light at a point in C relative to the ambient (lamp_ambient + sum of the lamps).
  double lamp_light(const Vec3& p_c) const;
  // Light cone on the drawn objects (low-resolution id buffer, one light factor per cell) and
  // the scene depth for motion blur.
  void light_objects(const cv::Rect& box, const Environment& env, const Pose& T_w_c);
  void marine_snow(cv::Mat* img, const Pose& T_w_c, double t_s, const CameraMotion& m);
  void motion_blur(cv::Mat* img, const CameraMotion& m);
  void apply_gain(cv::Mat* img, double t_s);
  bool lit() const { return !style_.lamps.empty(); }
  // (Re)build the tables and maps of the effects when their parameters changed.
  void prepare_effects();
  // Rasterise a drawn primitive into the low-resolution id buffer (light cone, blur depth).
  void mark(const std::vector<cv::Point2d>& uv_ideal, const Plane& plane);
  CameraModel cam_;
  // The ideal (pinhole) canvas objects are drawn on: the camera's K shifted by
  // a margin so that it covers every pixel of the distorted image.
  CameraModel ideal_cam_;
  cv::Point canvas_off_{0, 0};
  RenderStyle style_;
  std::mt19937_64 rng_;
  cv::Mat map1_, map2_;            // distortion remap (ideal -> distorted)
  cv::Mat noise_pos_, noise_neg_;  // noise bank
  cv::Mat glare_;                  // low-res caustic pattern, CV_32F
  cv::Mat low_ideal_, low_dist_, ideal_, tmp_;
  cv::Mat cached_;
  uint64_t cached_sig_ = 0;
  std::vector<cv::Vec3d> low_rays_, low_rays_distorted_;
  // Effects, each with its own generator (seeded from the camera's seed).
  std::mt19937_64 drop_rng_, gain_rng_, snow_rng_;
  bool in_drop_burst_ = false;
  double ae_gain_ = -1, step_gain_ = 1, last_gain_ = 1, gain_t_s_ = -1;
  double last_blur_px_ = 0;
  // Light cone: per-primitive planes for the id buffer, the factor map, vignetting map.
  std::vector<Plane> planes_;
  bool mark_ = false;                         // fill the id buffer while drawing
  std::vector<std::vector<float>> beam_lut_;  // per lamp, by sqrt((1 - cos angle) / 2)
  std::vector<float> range_lut_;              // exp(-c (r - 1)) / r^2 by r
  std::vector<Lamp> lut_lamps_;
  struct LampF {
    float p[3], a[3], intensity;
  };
  std::vector<LampF> lamps_f_;
  std::vector<float> beam_ideal_, beam_distorted_;  // background beam maps per cell
  double lut_c_ = -1, vignette_v_ = -1;
  cv::Mat ids_low_, light_low_, light_full_, vignette_;
  std::vector<uint16_t> light_row_;                    // one row of the light factor, per channel
  double scene_inv_depth_ = 0, cached_inv_depth_ = 0;  // 1 / depth of the scene, 1/m
  double cached_mean_dn_ = 0;
  // Marine snow: particle positions in W, the sprite bank.
  std::vector<Vec3> snow_w_;
  std::vector<float> snow_size_;  // diameter / mean diameter, per particle
  double snow_t_s_ = -1;
  std::vector<cv::Mat> sprites_;  // Gaussian dots, CV_32F, peak 1, by radius
  const Renderer* snow_leader_ = nullptr;
};

// Generate the panel template image (deterministic for a seed): a
// texture-rich poster with a frame, blocks, circles, lines and text.
cv::Mat make_panel_template(int width_px, int height_px, uint64_t seed);
// A tiled seabed texture (sand) or tank-floor tiles.
cv::Mat make_seabed_texture(const std::string& kind, int size_px, uint64_t seed);
// An ArUco DICT_4X4_50 marker with a one-cell white border, BGR.
cv::Mat make_marker(int id, int side_px);

}  // namespace triton::sim
