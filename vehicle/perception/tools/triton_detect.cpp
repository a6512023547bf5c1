// triton-detect: run an onboard detector on image files (tank debugging).
//
//   triton-detect panel --template T.png --image I.png [--camera C.yml]
//                       [--panel-size W H] [--config D.pbtxt] [--json]
//   triton-detect valve --left L.png --right R.png --stereo S.yml
//                       [--config V.pbtxt] [--histogram H.yml] [--json]
//   triton-detect marker --image I.png --camera C.yml --dictionary NAME
//                        --marker-size M [--config M.pbtxt] [--json]
//   triton-detect train-valve --image I.png --mask M.png [--image2 I2.png
//                        --mask2 M2.png] --out H.yml [--config V.pbtxt]
//
// Exit status: 0 found, 1 not found, 2 bad input (message on stderr).
// Subcommands are a table (name -> options -> handler): one entry per
// detector.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "triton/config.hpp"
#include "triton/geometry.hpp"
#include "triton/perception/marker_detector.hpp"
#include "triton/perception/panel_detector.hpp"
#include "triton/perception/valve_detector.hpp"

namespace {

// A bad command line or input file: exit 2 with the message.
struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct OptionSpec {
  std::string name;  // without the leading "--"
  int arity;         // number of values (0 = flag)
  bool required;
  std::string help;
};

struct Subcommand {
  std::string summary;
  std::vector<OptionSpec> options;
  std::function<int(const std::map<std::string, std::vector<std::string>>&)> run;
};

std::map<std::string, std::vector<std::string>> parse_options(
    const std::vector<OptionSpec>& spec, const std::vector<std::string>& args) {
  std::map<std::string, std::vector<std::string>> out;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.rfind("--", 0) != 0)
      throw BadInput("unexpected argument '" + a + "'");
    const std::string name = a.substr(2);
    const OptionSpec* s = nullptr;
    for (const auto& o : spec)
      if (o.name == name)
        s = &o;
    if (!s)
      throw BadInput("unknown option '" + a + "'");
    if (out.count(name))
      throw BadInput("option '" + a + "' given twice");
    std::vector<std::string> vals;
    for (int k = 0; k < s->arity; ++k) {
      if (i + 1 >= args.size())
        throw BadInput("option '" + a + "' needs " + std::to_string(s->arity) + " value(s)");
      vals.push_back(args[++i]);
    }
    out[name] = vals;
  }
  for (const auto& o : spec)
    if (o.required && !out.count(o.name))
      throw BadInput("missing --" + o.name);
  return out;
}

double to_number(const std::string& s, const std::string& what) {
  try {
    size_t pos = 0;
    const double v = std::stod(s, &pos);
    if (pos != s.size() || !std::isfinite(v))
      throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw BadInput(what + ": '" + s + "' is not a number");
  }
}

cv::Mat read_image(const std::string& path, const std::string& what) {
  cv::Mat img = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (img.empty())
    throw BadInput(what + " '" + path + "': missing or not a readable image");
  return img;
}

std::string num(double v) {
  if (!std::isfinite(v))
    return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

int run_panel(const std::map<std::string, std::vector<std::string>>& o) {
  triton::config::PanelDetectorConfig cfg;
  if (o.count("config")) {
    try {
      cfg = triton::config::load<triton::config::PanelDetectorConfig>(o.at("config")[0]);
    } catch (const std::exception& e) {
      throw BadInput(e.what());
    }
  }
  if (o.count("panel-size")) {
    const double w = to_number(o.at("panel-size")[0], "--panel-size W");
    const double h = to_number(o.at("panel-size")[1], "--panel-size H");
    if (!(w > 0 && h > 0))
      throw BadInput("--panel-size: W and H must be > 0 m");
    cfg.set_panel_width_m(w);
    cfg.set_panel_height_m(h);
  }
  const cv::Mat tpl = read_image(o.at("template")[0], "template");
  const cv::Mat img = read_image(o.at("image")[0], "image");
  std::optional<triton::perception::CameraModel> cam;
  if (o.count("camera")) {
    try {
      cam = triton::perception::load_camera_yaml(o.at("camera")[0]);
    } catch (const std::exception& e) {
      throw BadInput(e.what());
    }
  }
  std::optional<triton::perception::PanelDetector> det;
  try {
    det.emplace(cfg, tpl, cam);
  } catch (const std::invalid_argument& e) {
    throw BadInput(e.what());
  }
  const auto t0 = std::chrono::steady_clock::now();
  const triton::perception::PanelDetection d = det->detect(img);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (o.count("json")) {
    std::ostringstream js;
    js << "{\"found\": " << (d.found ? "true" : "false") << ", \"inliers\": " << d.inliers;
    if (d.found) {
      js << ", \"homography\": [";
      for (int i = 0; i < 9; ++i)
        js << (i ? ", " : "") << num(d.h(i / 3, i % 3) / d.h(2, 2));
      js << "], \"corners_px\": [";
      for (int i = 0; i < 4; ++i)
        js << (i ? ", " : "") << "[" << num(d.corners_px[static_cast<size_t>(i)].x) << ", "
           << num(d.corners_px[static_cast<size_t>(i)].y) << "]";
      js << "]";
    } else {
      js << ", \"homography\": null, \"corners_px\": null";
    }
    if (cam && d.found && d.has_pose) {
      const Eigen::Vector3d rpy = triton::geometry::rpy_zyx(d.r_c_p);
      js << ", \"pose\": {\"t_m\": [" << num(d.p_c_p_m.x()) << ", " << num(d.p_c_p_m.y()) << ", "
         << num(d.p_c_p_m.z()) << "], \"rpy_rad\": [" << num(rpy.x()) << ", " << num(rpy.y())
         << ", " << num(rpy.z()) << "]}";
    } else if (cam) {
      js << ", \"pose\": null";
    }
    js << ", \"time_ms\": " << num(ms) << ", \"matches\": " << d.matches
       << ", \"reprojection_px\": " << num(d.reprojection_px) << ", \"detail\": \"" << d.detail
       << "\"}";
    std::cout << js.str() << std::endl;
  } else {
    std::cout << (d.found ? "found" : "not found") << ": " << d.detail << ", " << d.inliers
              << " inliers of " << d.matches << " matches, " << num(ms) << " ms\n";
    if (d.found) {
      static const char* names[4] = {"TL", "TR", "BR", "BL"};
      for (int i = 0; i < 4; ++i)
        std::cout << "  " << names[i] << " " << num(d.corners_px[static_cast<size_t>(i)].x) << " "
                  << num(d.corners_px[static_cast<size_t>(i)].y) << " px\n";
      if (d.has_pose) {
        const Eigen::Vector3d rpy = triton::geometry::rpy_zyx(d.r_c_p);
        std::cout << "  panel in camera: t " << num(d.p_c_p_m.x()) << " " << num(d.p_c_p_m.y())
                  << " " << num(d.p_c_p_m.z()) << " m, rpy " << num(rpy.x()) << " " << num(rpy.y())
                  << " " << num(rpy.z()) << " rad\n";
      }
    }
  }
  return d.found ? 0 : 1;
}

cv::Mat read_colour(const std::string& path, const std::string& what) {
  cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  if (img.empty())
    throw BadInput(what + " '" + path + "': missing or not a readable image");
  return img;
}

std::string pose_json(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d t = T.translation();
  const Eigen::Vector4d q = triton::perception::quat_xyzw(T.linear());
  const Eigen::Vector3d rpy = triton::geometry::rpy_zyx(T.linear());
  std::ostringstream js;
  js << "{\"t_m\": [" << num(t.x()) << ", " << num(t.y()) << ", " << num(t.z())
     << "], \"q_xyzw\": [" << num(q(0)) << ", " << num(q(1)) << ", " << num(q(2)) << ", "
     << num(q(3)) << "], \"rpy_rad\": [" << num(rpy.x()) << ", " << num(rpy.y()) << ", "
     << num(rpy.z()) << "]}";
  return js.str();
}

std::string pose_text(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d t = T.translation();
  const Eigen::Vector3d rpy = triton::geometry::rpy_zyx(T.linear());
  std::ostringstream os;
  os << "t " << num(t.x()) << " " << num(t.y()) << " " << num(t.z()) << " m, rpy " << num(rpy.x())
     << " " << num(rpy.y()) << " " << num(rpy.z()) << " rad";
  return os.str();
}

template <typename T>
T load_config_or(const std::map<std::string, std::vector<std::string>>& o, const char* key) {
  if (!o.count(key))
    return T{};
  try {
    return triton::config::load<T>(o.at(key)[0]);
  } catch (const std::exception& e) {
    throw BadInput(e.what());
  }
}

// The histogram file: --histogram, else the config's histogram_file next to --config.
std::string histogram_path(const std::map<std::string, std::vector<std::string>>& o,
                           const triton::config::ValveDetectorConfig& cfg) {
  if (o.count("histogram"))
    return o.at("histogram")[0];
  std::filesystem::path p(cfg.histogram_file());
  if (p.is_relative() && o.count("config"))
    p = std::filesystem::path(o.at("config")[0]).parent_path() / p;
  return p.string();
}

int run_valve(const std::map<std::string, std::vector<std::string>>& o) {
  const auto cfg = load_config_or<triton::config::ValveDetectorConfig>(o, "config");
  if (!o.count("histogram") && !o.count("config"))
    throw BadInput("need --histogram H.yml or --config V.pbtxt (its histogram_file)");
  triton::perception::HueSatHistogram hist;
  triton::perception::StereoModel stereo;
  try {
    hist = triton::perception::load_histogram(histogram_path(o, cfg));
    stereo = triton::perception::load_stereo_yaml(o.at("stereo")[0]);
  } catch (const std::exception& e) {
    throw BadInput(e.what());
  }
  const cv::Mat l = read_colour(o.at("left")[0], "left");
  const cv::Mat r = read_colour(o.at("right")[0], "right");
  std::optional<triton::perception::ValveDetector> det;
  try {
    det.emplace(cfg, hist, stereo);
  } catch (const std::invalid_argument& e) {
    throw BadInput(e.what());
  }
  if (o.count("mask-out")) {
    cv::Mat both;
    cv::hconcat(det->marker_mask(l), det->marker_mask(r), both);
    cv::imwrite(o.at("mask-out")[0], both);
  }
  const auto t0 = std::chrono::steady_clock::now();
  const triton::perception::ValveDetection d = det->detect(l, r);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (o.count("json")) {
    std::ostringstream js;
    js << "{\"found\": " << (d.found ? "true" : "false") << ", \"blobs_left\": " << d.blobs_left
       << ", \"blobs_right\": " << d.blobs_right << ", \"matches\": " << d.matches;
    if (d.found) {
      js << ", \"pose\": " << pose_json(d.T_c_v) << ", \"residual_m\": " << num(d.residual_m)
         << ", \"points_c_m\": [";
      for (size_t i = 0; i < 4; ++i)
        js << (i ? ", " : "") << "[" << num(d.points_c[i].x()) << ", " << num(d.points_c[i].y())
           << ", " << num(d.points_c[i].z()) << "]";
      js << "]";
    } else {
      js << ", \"pose\": null";
    }
    js << ", \"time_ms\": " << num(ms) << ", \"detail\": \"" << d.detail << "\"}";
    std::cout << js.str() << std::endl;
  } else {
    std::cout << (d.found ? "found" : "not found") << ": " << d.detail << ", blobs " << d.blobs_left
              << "/" << d.blobs_right << ", " << num(ms) << " ms\n";
    if (d.found)
      std::cout << "  valve in left camera: " << pose_text(d.T_c_v) << ", residual "
                << num(d.residual_m * 1000) << " mm\n";
  }
  return d.found ? 0 : 1;
}

int run_marker(const std::map<std::string, std::vector<std::string>>& o) {
  auto cfg = load_config_or<triton::config::MarkerDetectorConfig>(o, "config");
  cfg.set_dictionary(o.at("dictionary")[0]);
  const double size = to_number(o.at("marker-size")[0], "--marker-size");
  if (!(size > 0))
    throw BadInput("--marker-size: must be > 0 m");
  triton::perception::CameraModel cam;
  try {
    cam = triton::perception::load_camera_yaml(o.at("camera")[0]);
  } catch (const std::exception& e) {
    try {  // a stereo calibration: its left camera
      cam = triton::perception::load_stereo_yaml(o.at("camera")[0]).left;
    } catch (const std::exception&) {
      throw BadInput(e.what());
    }
  }
  const cv::Mat img = read_image(o.at("image")[0], "image");
  std::optional<triton::perception::MarkerDetector> det;
  try {
    det.emplace(cfg, cam);
  } catch (const std::invalid_argument& e) {
    throw BadInput(e.what());
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto markers = det->detect_sized(img, {}, size);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (o.count("json")) {
    std::ostringstream js;
    js << "{\"found\": " << (markers.empty() ? "false" : "true") << ", \"markers\": [";
    for (size_t i = 0; i < markers.size(); ++i) {
      js << (i ? ", " : "") << "{\"id\": " << markers[i].id
         << ", \"pose\": " << pose_json(markers[i].T_c_m) << ", \"corners_px\": [";
      for (size_t k = 0; k < 4; ++k)
        js << (k ? ", " : "") << "[" << num(markers[i].corners_px[k].x) << ", "
           << num(markers[i].corners_px[k].y) << "]";
      js << "], \"reprojection_px\": " << num(markers[i].reprojection_px) << "}";
    }
    js << "], \"time_ms\": " << num(ms) << "}";
    std::cout << js.str() << std::endl;
  } else {
    std::cout << (markers.empty() ? "not found" : "found") << ": " << markers.size()
              << " marker(s), " << num(ms) << " ms\n";
    for (const auto& m : markers)
      std::cout << "  id " << m.id << " in camera: " << pose_text(m.T_c_m) << "\n";
  }
  return markers.empty() ? 1 : 0;
}

int run_train_valve(const std::map<std::string, std::vector<std::string>>& o) {
  const auto cfg = load_config_or<triton::config::ValveDetectorConfig>(o, "config");
  std::vector<cv::Mat> images, masks;
  for (const auto& [ik, mk] :
       {std::pair<std::string, std::string>{"image", "mask"}, {"image2", "mask2"}}) {
    if (!o.count(ik) && !o.count(mk))
      continue;
    if (!o.count(ik) || !o.count(mk))
      throw BadInput("--" + ik + " and --" + mk + " go together");
    images.push_back(read_colour(o.at(ik)[0], ik));
    masks.push_back(read_image(o.at(mk)[0], mk));
    if (masks.back().size() != images.back().size())
      throw BadInput("--" + mk + ": not the size of --" + ik);
  }
  triton::perception::HueSatHistogram h;
  try {
    h = triton::perception::train_hue_sat_histogram(images, masks, static_cast<int>(cfg.hue_bins()),
                                                    static_cast<int>(cfg.sat_bins()));
    triton::perception::save_histogram(h, o.at("out")[0]);
  } catch (const std::exception& e) {
    throw BadInput(e.what());
  }
  int px = 0;
  for (const auto& m : masks)
    px += cv::countNonZero(m);
  std::cout << "trained a " << h.hue_bins << " x " << h.sat_bins << " hue-saturation histogram on "
            << px << " marker pixels -> " << o.at("out")[0] << "\n";
  return 0;
}

std::map<std::string, Subcommand> subcommands() {
  std::map<std::string, Subcommand> t;
  t["panel"] = Subcommand{
      "find the textured docking panel (ORB + homography [+ pose with --camera])",
      {{"template", 1, true, "T.png   photograph of the panel face"},
       {"image", 1, true, "I.png   image to search"},
       {"camera", 1, false, "C.yml   OpenCV calibration (camera_matrix, distortion_coefficients)"},
       {"panel-size", 2, false, "W H     physical size of the template, m (default from config)"},
       {"config", 1, false, "D.pbtxt PanelDetectorConfig (proto/triton/config/perception.proto)"},
       {"json", 0, false, "        print one JSON object"}},
      run_panel};
  t["valve"] = Subcommand{
      "find the T-handle valve in a rectified stereo pair (red markers, triangulation, SVD fit)",
      {{"left", 1, true, "L.png   left image"},
       {"right", 1, true, "R.png   right image"},
       {"stereo", 1, true, "S.yml   stereo calibration (K1 D1 K2 D2 R T)"},
       {"config", 1, false, "V.pbtxt ValveDetectorConfig (its histogram_file is next to it)"},
       {"histogram", 1, false, "H.yml   trained histogram (train-valve)"},
       {"mask-out", 1, false, "M.png   write the left|right marker masks (debugging)"},
       {"json", 0, false, "        print one JSON object"}},
      run_valve};
  t["marker"] = Subcommand{
      "find ArUco markers and their poses",
      {{"image", 1, true, "I.png   image to search"},
       {"camera", 1, true, "C.yml   OpenCV calibration (camera_matrix / K1, distortion)"},
       {"dictionary", 1, true, "NAME    e.g. DICT_4X4_50"},
       {"marker-size", 1, true, "M       marker side (black border), m"},
       {"config", 1, false, "M.pbtxt MarkerDetectorConfig"},
       {"json", 0, false, "        print one JSON object"}},
      run_marker};
  t["train-valve"] =
      Subcommand{"train the valve markers' hue-saturation histogram on images and masks",
                 {{"image", 1, true, "I.png   training image (BGR)"},
                  {"mask", 1, true, "M.png   its mask (non-zero = marker pixel)"},
                  {"image2", 1, false, "I2.png  a second training image"},
                  {"mask2", 1, false, "M2.png  its mask"},
                  {"out", 1, true, "H.yml   histogram file to write"},
                  {"config", 1, false, "V.pbtxt ValveDetectorConfig (bins)"}},
                 run_train_valve};
  return t;
}

void usage(std::ostream& os, const std::map<std::string, Subcommand>& t) {
  os << "usage: triton-detect SUBCOMMAND [options]\n";
  for (const auto& [name, sc] : t) {
    os << "\n  " << name << ": " << sc.summary << "\n";
    for (const auto& o : sc.options)
      os << "    --" << o.name << " " << o.help << (o.required ? " (required)" : "") << "\n";
  }
  os << "\nexit status: 0 found, 1 not found, 2 bad input\n";
}

}  // namespace

int main(int argc, char** argv) {
  const auto table = subcommands();
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    usage(args.empty() ? std::cerr : std::cout, table);
    return args.empty() ? 2 : 0;
  }
  const auto it = table.find(args[0]);
  if (it == table.end()) {
    std::cerr << "triton-detect: unknown subcommand '" << args[0] << "'\n";
    usage(std::cerr, table);
    return 2;
  }
  try {
    const auto opts = parse_options(it->second.options, {args.begin() + 1, args.end()});
    return it->second.run(opts);
  } catch (const BadInput& e) {
    std::cerr << "triton-detect " << args[0] << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "triton-detect " << args[0] << ": error: " << e.what() << "\n";
    return 2;
  }
}
