// triton-campaign: docking trials in lock-step in-process (simulator + onboard autonomy),
// scored with ground truth. See docs/campaigns.md.
//   triton-campaign --scenario NAME --trials N --seed K --jobs J --report out.json [--plots DIR]
//   triton-campaign --protocol paper-tank|paper-sea [--seed K] [--jobs J] [--report ..] [--plots
//   ..]
//   triton-campaign --protocol paper-manipulation [--trials N] [--scenarios a,b] [--seed K] ...
//   --world as-built (default) | nominal
//   --latency none | measured (default for the paper protocols) | <fixed ms>, --latency-scale S
//   --calibrated: the vehicle calibrates its cameras on each trial's world first
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "campaign.hpp"
#include "triton/phase.hpp"

namespace tc = triton::campaign;

namespace {

struct Stats {
  double mean = 0, sigma = 0;
  int n = 0;
};

// `jobs` threads (1..64) each running `worker` (which takes trials until none is left), then
// the end of the progress line.
void run_workers(int jobs, const std::function<void()>& worker) {
  std::vector<std::thread> pool;
  for (int j = 0; j < std::clamp(jobs, 1, 64); ++j)
    pool.emplace_back(worker);
  for (auto& t : pool)
    t.join();
  std::fprintf(stderr, "\n");
}

Stats stats(const std::vector<double>& v) {
  Stats s;
  s.n = static_cast<int>(v.size());
  if (v.empty())
    return s;
  for (double x : v)
    s.mean += x;
  s.mean /= s.n;
  if (s.n > 1) {
    for (double x : v)
      s.sigma += (x - s.mean) * (x - s.mean);
    s.sigma = std::sqrt(s.sigma / (s.n - 1));
  }
  return s;
}

std::string jstr(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\')
      o += '\\';
    if (c == '\n') {
      o += "\\n";
      continue;
    }
    o += c;
  }
  return o + "\"";
}

// A protobuf message as one line of JSON (field names as in the .proto).
std::string pjson(const google::protobuf::Message& m) {
  std::string out;
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  (void)google::protobuf::util::MessageToJsonString(m, &out, o);
  return out;
}

const char* world_name(triton::config::SimWorld w) {
  return w == triton::config::WORLD_AS_BUILT ? "as-built" : "nominal";
}

// Which seed range a run used (docs/campaigns.md "Seeds").
std::string seed_range(std::uint64_t first, std::uint64_t n) {
  const std::uint64_t last = first + (n > 0 ? n - 1 : 0);
  bool reporting = true;  // every seed of the run
  for (std::uint64_t s = first; s <= last; ++s)
    reporting = reporting && tc::reporting_seed(s);
  return "seeds " + std::to_string(first) + "-" + std::to_string(last) +
         (reporting ? " (reporting range: no tuning used them)"
                    : " (development range: tuning may have used them)");
}

// The latency mode as JSON: {"mode": .., "scale": ..} or {"mode": "fixed", "fixed_ms": ..}.
std::string latency_json(const tc::LatencySpec& l) {
  std::ostringstream o;
  o.precision(6);
  switch (l.mode) {
    case tc::LatencySpec::Mode::kMeasured:
      o << "{\"mode\": \"measured\", \"scale\": " << l.scale << "}";
      break;
    case tc::LatencySpec::Mode::kFixed:
      o << "{\"mode\": \"fixed\", \"fixed_ms\": " << l.fixed_s * 1e3 << "}";
      break;
    case tc::LatencySpec::Mode::kNone:
      o << "{\"mode\": \"none\"}";
      break;
  }
  return o.str();
}

// One trial's compute time and latency figures as JSON.
std::string timing_json(const tc::TimingStats& t) {
  std::ostringstream o;
  o.precision(6);
  o << "{\"latency\": " << jstr(t.latency) << ", \"updates\": " << t.updates
    << ", \"compute_ms\": {\"p50\": " << t.compute_p50_ms << ", \"p99\": " << t.compute_p99_ms
    << ", \"max\": " << t.compute_max_ms << "}, \"latency_max_ms\": " << t.latency_max_ms
    << ", \"overruns\": " << t.overruns << ", \"frames_skipped\": " << t.frames_skipped << "}";
  return o.str();
}

// Per trial: the compute time of the vehicle's updates and what the latency mode made of it.
void print_timing(const std::vector<std::string>& names,
                  const std::vector<const tc::TimingStats*>& timing) {
  std::printf(
      "\nvehicle compute time per trial (wall clock of each update):\n| trial | latency | "
      "updates | compute p50 / p99 / max, ms | latency max, ms | overruns | frames skipped "
      "|\n|---|---|---|---|---|---|---|\n");
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto& t = *timing[i];
    std::printf("| %s | %s | %u | %.2f / %.2f / %.2f | %.1f | %u | %u |\n", names[i].c_str(),
                t.latency.c_str(), t.updates, t.compute_p50_ms, t.compute_p99_ms, t.compute_max_ms,
                t.latency_max_ms, t.overruns, t.frames_skipped);
  }
}

struct Summary {
  int n = 0, ok = 0;
  double lo = 0, hi = 0;
  Stats time;
  double time_max = 0;
  Stats t[4], e[4];  // predock error true / estimated: x y z (m), yaw (rad)
  // The filter's pre-dock estimate: its error (estimated - true) RMS and its own 1-sigma
  // RMS, over the trials: x y z (m), yaw (rad).
  double nav_err_rms[4] = {0, 0, 0, 0}, nav_sigma_rms[4] = {0, 0, 0, 0};
  double believed_sigma_rms[4] = {0, 0, 0, 0};  // the same with the calibration's residual
  std::map<std::string, int> failures;
  int infeasible = 0;  // drawn worlds that cannot be done: not counted in n
};

Summary summarise(const std::vector<tc::TrialResult>& rs) {
  Summary s;
  s.n = static_cast<int>(rs.size());
  std::vector<double> times, tv[4], ev[4];
  for (const auto& r : rs) {
    if (!r.infeasible.empty()) {
      ++s.infeasible;
      --s.n;
      continue;
    }
    if (r.success) {
      ++s.ok;
      times.push_back(r.docking_time_s);
      s.time_max = std::max(s.time_max, r.docking_time_s);
    } else {
      std::string key = r.failure.substr(0, r.failure.find(" ("));
      ++s.failures[key];
    }
    if (r.predock_valid)
      for (int k = 0; k < 4; ++k) {
        tv[k].push_back(r.predock_true(k));
        ev[k].push_back(r.predock_est(k));
        const double err = r.predock_est(k) - r.predock_true(k);
        s.nav_err_rms[k] += err * err;
        s.nav_sigma_rms[k] += r.predock_nav_sigma(k) * r.predock_nav_sigma(k);
        s.believed_sigma_rms[k] += r.predock_believed_sigma(k) * r.predock_believed_sigma(k);
      }
  }
  for (int k = 0; k < 4; ++k) {
    const double n = std::max<std::size_t>(1, tv[k].size());
    s.nav_err_rms[k] = std::sqrt(s.nav_err_rms[k] / n);
    s.nav_sigma_rms[k] = std::sqrt(s.nav_sigma_rms[k] / n);
    s.believed_sigma_rms[k] = std::sqrt(s.believed_sigma_rms[k] / n);
  }
  std::tie(s.lo, s.hi) = tc::wilson95(s.ok, s.n);
  s.time = stats(times);
  for (int k = 0; k < 4; ++k) {
    s.t[k] = stats(tv[k]);
    s.e[k] = stats(ev[k]);
  }
  return s;
}

std::string summary_json(const Summary& s) {
  std::ostringstream o;
  o.precision(6);
  const char* ax[4] = {"x_m", "y_m", "z_m", "yaw_rad"};
  o << "{\"trials\": " << s.n << ", \"successes\": " << s.ok
    << ", \"success_rate\": " << (s.n ? static_cast<double>(s.ok) / s.n : 0.0)
    << ", \"wilson95\": [" << s.lo << ", " << s.hi
    << "], \"docking_time_s\": {\"mean\": " << s.time.mean << ", \"max\": " << s.time_max
    << ", \"n\": " << s.time.n << "}";
  for (int which = 0; which < 2; ++which) {
    o << ", \"pre_dock_error_" << (which == 0 ? "true" : "estimated") << "\": {";
    for (int k = 0; k < 4; ++k) {
      const Stats& st = which == 0 ? s.t[k] : s.e[k];
      o << (k ? ", " : "") << "\"" << ax[k] << "\": {\"mean\": " << st.mean
        << ", \"sigma\": " << st.sigma << ", \"n\": " << st.n << "}";
    }
    o << "}";
  }
  o << ", \"pre_dock_estimate\": {";
  for (int k = 0; k < 4; ++k)
    o << (k ? ", " : "") << "\"" << ax[k] << "\": {\"error_rms\": " << s.nav_err_rms[k]
      << ", \"filter_sigma_rms\": " << s.nav_sigma_rms[k]
      << ", \"believed_sigma_rms\": " << s.believed_sigma_rms[k] << "}";
  o << "}";
  o << ", \"failures\": {";
  bool first = true;
  for (const auto& [k, v] : s.failures) {
    o << (first ? "" : ", ") << jstr(k) << ": " << v;
    first = false;
  }
  o << "}, \"infeasible_worlds\": " << s.infeasible << "}";
  return o.str();
}

// The calibration day's errors against the world's truth, as JSON.
std::string calibration_json(const std::optional<tc::CalibrationDay>& c) {
  if (!c)
    return "null";
  std::ostringstream o;
  o.precision(6);
  o << "{\"failure\": " << jstr(c->failure) << ", \"front_fx_rel\": " << c->front_fx_rel
    << ", \"front_fy_rel\": " << c->front_fy_rel << ", \"front_cx_px\": " << c->front_cx_px
    << ", \"front_cy_px\": " << c->front_cy_px << ", \"front_rms_px\": " << c->front_rms_px
    << ", \"front_views\": " << c->front_views
    << ", \"mount_rotation_deg\": " << c->mount_rotation_deg
    << ", \"mount_position_m\": " << c->mount_position_m
    << ", \"stereo_baseline_rel\": " << c->stereo_baseline_rel
    << ", \"stereo_rotation_deg\": " << c->stereo_rotation_deg
    << ", \"stereo_rms_px\": " << c->stereo_rms_px << ", \"stereo_pairs\": " << c->stereo_pairs;
  if (!c->dynamics_refused.empty())
    o << ", \"dynamics_refused\": " << jstr(c->dynamics_refused);
  if (c->dynamics)
    o << ", \"dynamics\": {\"mass_rel\": " << c->dyn_mass_rel
      << ", \"damping_rel\": " << c->dyn_damping_rel
      << ", \"w_minus_b_rel\": " << c->dyn_buoyancy_rel << ", \"thrust_rel\": " << c->dyn_thrust_rel
      << ", \"reverse_rel\": " << c->dyn_reverse_rel << ", \"fit_ratio\": " << c->dyn_fit_ratio
      << "}";
  if (!c->heading_refused.empty())
    o << ", \"heading_refused\": " << jstr(c->heading_refused);
  if (c->heading)
    o << ", \"heading\": {\"dvl_yaw_err_deg\": " << c->dvl_yaw_err_deg
      << ", \"ahrs_offset_err_deg\": " << c->ahrs_offset_err_deg
      << ", \"ahrs_lumped_err_deg\": " << c->ahrs_lumped_err_deg
      << ", \"dvl_yaw_sigma_deg\": " << c->dvl_yaw_sigma_deg
      << ", \"ahrs_offset_sigma_deg\": " << c->ahrs_offset_sigma_deg << "}";
  o << "}";
  return o.str();
}

// One line on what the vehicle believed about its cameras, with the largest calibration errors.
template <class R>
void print_calibration(const std::vector<R>& results, bool calibrated) {
  if (!calibrated) {
    std::printf("cameras: the vehicle believes the drawings' files (config/vehicle/)\n");
    return;
  }
  double f = 0, b = 0, rot = 0, mr = 0, mp = 0;
  int n = 0;
  for (const auto& r : results) {
    if (!r.calibration || !r.calibration->failure.empty())
      continue;
    ++n;
    f = std::max({f, std::abs(r.calibration->front_fx_rel), std::abs(r.calibration->front_fy_rel)});
    b = std::max(b, std::abs(r.calibration->stereo_baseline_rel));
    rot = std::max(rot, r.calibration->stereo_rotation_deg);
    mr = std::max(mr, r.calibration->mount_rotation_deg);
    mp = std::max(mp, r.calibration->mount_position_m);
  }
  std::printf(
      "cameras: calibrated on each trial's world (%d calibrated): front focal error max "
      "%.3f %%, front mount error max %.3f deg %.1f mm, stereo baseline error max %.3f %%, "
      "rotation max %.3f deg\n",
      n, 100 * f, mr, 1e3 * mp, 100 * b, rot);
  double dm = 0, dd = 0, dt = 0;
  int nd = 0, failed = 0;
  for (const auto& r : results) {
    if (r.calibration && !r.calibration->dynamics_refused.empty())
      ++failed;
    if (!r.calibration || !r.calibration->dynamics)
      continue;
    ++nd;
    dm = std::max(dm, r.calibration->dyn_mass_rel);
    dd = std::max(dd, r.calibration->dyn_damping_rel);
    dt = std::max(dt, r.calibration->dyn_thrust_rel);
  }
  if (nd > 0 || failed > 0)
    std::printf(
        "dynamics: identified on %d worlds (%d fits refused: the drawing's model kept): mass "
        "error max %.1f %%, damping term error max %.0f %%, thrust share error max %.2f %%\n",
        nd, failed, 100 * dm, 100 * dd, 100 * dt);
  double hd = 0, ho = 0, hl = 0;
  int nh = 0, hfailed = 0;
  for (const auto& r : results) {
    if (r.calibration && !r.calibration->heading_refused.empty())
      ++hfailed;
    if (!r.calibration || !r.calibration->heading)
      continue;
    ++nh;
    hd = std::max(hd, std::abs(r.calibration->dvl_yaw_err_deg));
    ho = std::max(ho, std::abs(r.calibration->ahrs_offset_err_deg));
    hl = std::max(hl, std::abs(r.calibration->ahrs_lumped_err_deg));
  }
  if (nh > 0 || hfailed > 0)
    std::printf(
        "heading: calibrated on %d worlds (%d refused: 0 kept): DVL yaw error max %.3f deg, "
        "AHRS heading offset error max %.3f deg against its constant part, %.3f deg against "
        "the offset where it was measured (with the magnetic deviation)\n",
        nh, hfailed, hd, ho, hl);
}

std::string trial_json(const tc::TrialResult& r) {
  std::ostringstream o;
  o.precision(6);
  auto v4 = [&](const Eigen::Vector4d& v) {
    std::ostringstream q;
    q.precision(6);
    q << "{\"x_m\": " << v(0) << ", \"y_m\": " << v(1) << ", \"z_m\": " << v(2)
      << ", \"yaw_rad\": " << v(3) << "}";
    return q.str();
  };
  o << "{\"scenario\": " << jstr(r.spec.scenario) << ", \"seed\": " << r.spec.seed
    << ", \"world\": " << jstr(world_name(r.spec.world))
    << ", \"result\": " << jstr(r.success ? "success" : r.failure)
    << ", \"docking_time_s\": " << r.docking_time_s << ", \"attempts\": " << r.attempts
    << ", \"collisions\": " << r.collisions
    << ", \"final_phase\": " << jstr(triton::telemetry::Phase_Name(r.final_phase))
    << ", \"sim_time_s\": " << r.sim_time_s << ", \"wall_time_s\": " << r.wall_time_s
    << ", \"detections\": " << r.detections << ", \"detections_found\": " << r.detections_found
    << ", \"timing\": " << timing_json(r.timing);
  if (r.predock_valid)
    o << ", \"pre_dock_error_true\": " << v4(r.predock_true)
      << ", \"pre_dock_error_estimated\": " << v4(r.predock_est)
      << ", \"pre_dock_filter_sigma\": " << v4(r.predock_nav_sigma)
      << ", \"pre_dock_believed_sigma\": " << v4(r.predock_believed_sigma);
  o << ", \"phases\": [";
  for (std::size_t i = 0; i < r.phases.size(); ++i)
    o << (i ? ", " : "") << "{\"name\": " << jstr(r.phases[i].second)
      << ", \"start_s\": " << r.phases[i].first << "}";
  o << "], \"calibration\": " << calibration_json(r.calibration)
    << ", \"as_built\": " << pjson(r.as_built) << "}";
  return o.str();
}

void print_table(const std::string& title, const Summary& s, const char* paper_success,
                 bool with_sigmas) {
  std::printf("\n%s\n", title.c_str());
  std::printf("| figure | this run | paper |\n|---|---|---|\n");
  std::printf("| success | %d/%d (Wilson 95 %% %.2f-%.2f)%s | %s |\n", s.ok, s.n, s.lo, s.hi,
              s.infeasible > 0 ? " of the feasible worlds" : "", paper_success);
  std::printf("| docking time mean (max), s | %.1f (%.1f) | %s |\n", s.time.mean, s.time_max,
              with_sigmas ? "115" : "-");
  const char* ax[4] = {"x", "y", "z", "yaw"};
  const char* paper[4] = {"2.07 cm", "3.76 cm", "1.9 cm", "0.76 deg"};
  for (int k = 0; k < 4; ++k) {
    const double sc = k == 3 ? 180 / M_PI : 100;
    const char* u = k == 3 ? "deg" : "cm";
    std::printf("| pre-dock sigma %s, true (mean) | %.2f %s (%+.2f) | %s |\n", ax[k],
                s.t[k].sigma * sc, u, s.t[k].mean * sc, with_sigmas ? paper[k] : "-");
    std::printf("| pre-dock sigma %s, estimated (mean) | %.2f %s (%+.2f) | |\n", ax[k],
                s.e[k].sigma * sc, u, s.e[k].mean * sc);
  }
  for (int k = 0; k < 4; ++k) {
    const double sc = k == 3 ? 180 / M_PI : 100;
    const double e = s.nav_err_rms[k] > 0 ? s.nav_err_rms[k] : 1.0;
    std::printf(
        "| pre-dock estimate %s: error RMS / 1-sigma RMS, filter (with the camera calibration) "
        "| %.2f / %.2f (%.2f) %s, ratio %.2f (%.2f) | |\n",
        ax[k], s.nav_err_rms[k] * sc, s.nav_sigma_rms[k] * sc, s.believed_sigma_rms[k] * sc,
        k == 3 ? "deg" : "cm", s.nav_sigma_rms[k] / e, s.believed_sigma_rms[k] / e);
  }
  for (const auto& [k, v] : s.failures)
    std::printf("| failure: %s | %d | |\n", k.c_str(), v);
  if (s.infeasible > 0)
    std::printf("| infeasible worlds (not scored) | %d | |\n", s.infeasible);
}

struct ManipRun {
  std::vector<std::string> scenarios{"tank", "tank_currents", "sea"};
  int trials = 20;  // per scenario
  std::uint64_t seed = 1;
  int jobs = 1;
  triton::config::SimWorld world = triton::config::WORLD_AS_BUILT;
  std::string report;
  int min_successes = -1;  // over all scenarios
  tc::LatencySpec latency;
  bool calibrated = false;
};

// The tables of one scenario's manipulation trials; returns its summary as JSON.
std::string print_manipulation(const std::string& scenario,
                               const std::vector<const tc::ManipTrialResult*>& results,
                               const tc::Repeatability& rep, int* successes, int* scored) {
  int k = 0, n = 0, infeasible = 0;
  std::map<std::string, std::vector<double>> wp;
  std::vector<std::string> order;
  std::map<std::string, int> failures;
  for (const auto* r : results) {
    if (!r->infeasible.empty()) {
      ++infeasible;
      continue;
    }
    ++n;
    k += r->success ? 1 : 0;
    if (!r->success)
      ++failures[r->failure.substr(0, r->failure.find(" ("))];
    for (const auto& [name, e] : r->waypoint_errors_true_m) {
      if (!wp.count(name))
        order.push_back(name);
      wp[name].push_back(e);
    }
  }
  *successes += k;
  *scored += n;
  const auto [lo, hi] = tc::wilson95(k, n);
  std::printf("\npaper-manipulation: %d trials in %s\n", n, scenario.c_str());
  std::printf("| figure | this run | paper / goal |\n|---|---|---|\n");
  std::printf(
      "| manipulation success | %d/%d (Wilson 95 %% %.2f-%.2f) | ~80 %% tank, ~60 %% sea / >= 90 "
      "%% |\n",
      k, n, lo, hi);
  std::ostringstream wj;
  wj.precision(6);
  bool first = true;
  for (const auto& name : order) {
    const auto& v = wp[name];
    double se = 0, mx = 0;
    for (double e : v) {
      se += e * e;
      mx = std::max(mx, e);
    }
    const double rms = std::sqrt(se / static_cast<double>(v.size()));
    std::printf("| waypoint %s: RMS (max) true error, n | %.1f mm (%.1f), %zu | 2 mm / 3 mm |\n",
                name.c_str(), rms * 1e3, mx * 1e3, v.size());
    wj << (first ? "" : ", ") << jstr(name) << ": {\"rms_m\": " << rms << ", \"max_m\": " << mx
       << ", \"n\": " << v.size() << "}";
    first = false;
  }
  std::printf(
      "| valve detection repeatability, 30 s static: mean (sd) | %.2f mm (%.2f), %d/%d "
      "frames | 0.57 mm (0.53) |\n",
      rep.valve_mean_m * 1e3, rep.valve_sd_m * 1e3, rep.valve_found, rep.frames);
  std::printf(
      "| marker detection repeatability, 30 s static: mean (sd) | %.2f mm (%.2f), %d/%d "
      "frames | 0.9 mm (0.79) |\n",
      rep.marker_mean_m * 1e3, rep.marker_sd_m * 1e3, rep.marker_found, rep.frames);
  std::printf("| valve / marker bias (mean detection - truth) | %.2f / %.2f mm | |\n",
              rep.valve_bias_m * 1e3, rep.marker_bias_m * 1e3);
  // Contacts (docs/simulator.md "Contacts"): totals over the trials, and in how many.
  std::uint32_t arm_hits = 0, jams = 0, slips = 0;
  int with_arm = 0, with_jam = 0, with_slip = 0;
  for (const auto* r : results) {
    if (!r->infeasible.empty())
      continue;
    arm_hits += r->arm_collisions;
    jams += r->jams;
    slips += r->valve_slips;
    with_arm += r->arm_collisions > 0 ? 1 : 0;
    with_jam += r->jams > 0 ? 1 : 0;
    with_slip += r->valve_slips > 0 ? 1 : 0;
  }
  std::printf(
      "| arm collisions / hot-stab jams / valve slips: total (trials) | %u (%d) / %u (%d) "
      "/ %u (%d) | 0 |\n",
      arm_hits, with_arm, jams, with_jam, slips, with_slip);
  for (const auto& [f, c] : failures)
    std::printf("| failure: %s | %d | |\n", f.c_str(), c);
  if (infeasible > 0)
    std::printf("| infeasible worlds (not scored) | %d | |\n", infeasible);
  // Where the waypoint error comes from (scored with the truth; vectors in P, mean over the
  // trials, mm): true tip - believed tip (kinematics, joint estimate), the vehicle's target -
  // the true target (perception and T_a_c), and of that the part of the T_a_c estimate.
  std::map<std::string, std::vector<const tc::ManipTrialResult::WaypointSplit*>> split;
  for (const auto* r : results)
    for (const auto& w : r->waypoint_split)
      split[w.name].push_back(&w);
  // Two tables: the mean over the trials (what every world shares: a bias) and the RMS (the
  // spread from world to world, what the waypoint RMS is made of).
  for (const bool rms : {false, true}) {
    std::printf(
        "\nerror split, %s over trials (x y z in P, mm; joints mrad):\n| waypoint | true - "
        "believed tip | target - true target | of which T_a_c | joint est - true | connector "
        "T_c_h - true | tool beyond the marker, after the touch-off | true error, RMS per axis "
        "|\n|---|---|---|---|---|---|---|---|\n",
        rms ? "RMS" : "mean");
    for (const auto& name : order) {
      const auto& v = split[name];
      if (v.empty())
        continue;
      const double nv = static_cast<double>(v.size());
      auto stat = [&](auto term) {
        Eigen::VectorXd acc = Eigen::VectorXd::Zero(term(*v.front()).size());
        for (const auto* w : v) {
          const Eigen::VectorXd x = term(*w);
          acc += (rms ? Eigen::VectorXd(x.cwiseAbs2()) : x) / nv;
        }
        const Eigen::VectorXd out_mm = 1e3 * (rms ? Eigen::VectorXd(acc.cwiseSqrt()) : acc);
        return out_mm;  // a vector, not an expression over the temporaries above
      };
      using W = tc::ManipTrialResult::WaypointSplit;
      const Eigen::VectorXd a = stat([](const W&w) { return Eigen::VectorXd(w.tip_p); }),
                            b = stat([](const W&w) { return Eigen::VectorXd(w.target_p); }),
                            c = stat([](const W&w) { return Eigen::VectorXd(w.extrinsic_p); }),
                            q = stat([](const W&w) { return Eigen::VectorXd(w.joint_rad); }),
                            h = stat([](const W&w) { return Eigen::VectorXd(w.handle_p); }),
                            tl = stat([](const W&w) { return Eigen::VectorXd(w.tool_p); });
      Eigen::Vector3d e2 = Eigen::Vector3d::Zero();
      for (const auto* w : v)
        e2 += w->error_p.cwiseAbs2() / nv;
      std::printf(
          "| %s | %.1f %.1f %.1f | %.1f %.1f %.1f | %.1f %.1f %.1f | %.1f %.1f %.1f %.1f | %.1f "
          "%.1f %.1f | %.1f %.1f %.1f | %.1f %.1f %.1f |\n",
          name.c_str(), a(0), a(1), a(2), b(0), b(1), b(2), c(0), c(1), c(2), q(0), q(1), q(2),
          q(3), h(0), h(1), h(2), tl(0), tl(1), tl(2), std::sqrt(e2.x()) * 1e3,
          std::sqrt(e2.y()) * 1e3, std::sqrt(e2.z()) * 1e3);
    }
  }
  // What the vehicle believes of its accuracy against the truth: RMS over the trials of its
  // servo residual and of the error it expects (with its error budget), each over the RMS true
  // error (1: consistent; below 1: overconfident).
  std::printf(
      "\nbelieved and true waypoint errors, RMS over trials, mm (ratio to the true):\n| waypoint "
      "| true | servo residual (believed) | expected (residual + budget) |\n|---|---|---|---|\n");
  for (const auto& name : order) {
    const auto& v = split[name];
    if (v.empty())
      continue;
    double st = 0, sb = 0, se = 0;
    for (const auto* w : v) {
      st += w->error_p.squaredNorm();
      sb += w->error_est_m * w->error_est_m;
      se += w->error_expected_m * w->error_expected_m;
    }
    const double nv = static_cast<double>(v.size());
    const double t = std::sqrt(st / nv), b = std::sqrt(sb / nv), x = std::sqrt(se / nv);
    std::printf("| %s | %.1f | %.1f (%.2f) | %.1f (%.2f) |\n", name.c_str(), t * 1e3, b * 1e3,
                t > 0 ? b / t : 0.0, x * 1e3, t > 0 ? x / t : 0.0);
  }
  // The connector handle by source (the vehicle's estimates scored with the truth), at the
  // grasp (DETECT's) and at the plug (CONNECTOR_PLUG's fresh detections after the redock).
  std::printf(
      "\nconnector handle estimates, RMS (max) of |estimate - true| over trials, mm:\n| at | "
      "from the marker | from the valve | seen directly | used by the plan |\n|---|---|---|---|---|"
      "\n");
  for (const std::string name : {"connector_manipulation", "connector_plug"}) {
    // |estimate - true| of one source over the trials: RMS (max), count.
    struct Stat {
      double s2 = 0, mx = 0;
      int n = 0;
      void add(const Eigen::Vector3d& e) {
        s2 += e.squaredNorm();
        mx = std::max(mx, e.norm());
        ++n;
      }
      std::string cell() const {
        char b[64];
        std::snprintf(b, sizeof b, "%.1f (%.1f), %d", n > 0 ? std::sqrt(s2 / n) * 1e3 : 0.0,
                      mx * 1e3, n);
        return b;
      }
    } marker, valve, seen, used;
    for (const auto* w : split[name]) {
      if (!w->has_handle)
        continue;
      used.add(w->handle_p);
      if (w->has_marker)
        marker.add(w->handle_marker_p);
      if (w->has_valve)
        valve.add(w->handle_valve_p);
      if (w->has_seen)
        seen.add(w->handle_seen_p);
    }
    std::printf("| %s | %s | %s | %s | %s |\n", name.c_str(), marker.cell().c_str(),
                valve.cell().c_str(), seen.cell().c_str(), used.cell().c_str());
  }
  std::ostringstream o;
  o.precision(6);
  o << "{\"trials\": " << n << ", \"successes\": " << k << ", \"wilson95\": [" << lo << ", " << hi
    << "], \"infeasible_worlds\": " << infeasible
    << ", \"contacts\": {\"arm_collisions\": " << arm_hits
    << ", \"trials_with_arm_collisions\": " << with_arm << ", \"jams\": " << jams
    << ", \"trials_with_jams\": " << with_jam << ", \"valve_slips\": " << slips
    << ", \"trials_with_valve_slips\": " << with_slip << "}, \"failures\": {";
  first = true;
  for (const auto& [f, c] : failures) {
    o << (first ? "" : ", ") << jstr(f) << ": " << c;
    first = false;
  }
  o << "}, \"waypoint_errors_true_m\": {" << wj.str()
    << "}, \"repeatability\": {\"frames\": " << rep.frames
    << ", \"valve\": {\"mean_m\": " << rep.valve_mean_m << ", \"sd_m\": " << rep.valve_sd_m
    << ", \"found\": " << rep.valve_found << ", \"bias_m\": " << rep.valve_bias_m
    << "}, \"marker\": {\"mean_m\": " << rep.marker_mean_m << ", \"sd_m\": " << rep.marker_sd_m
    << ", \"found\": " << rep.marker_found << ", \"bias_m\": " << rep.marker_bias_m << "}}}";
  return o.str();
}

// The full intervention: N trials per scenario and the 30 s static repeatability of each.
int run_manipulation(const std::string& root, const ManipRun& run) {
  const int trials = run.trials > 0 ? run.trials : 20;
  const std::size_t S = run.scenarios.size();
  const std::size_t total = S * static_cast<std::size_t>(trials);
  std::vector<tc::ManipTrialResult> results(total);
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0}, ok{0};
  std::mutex mu;
  std::string error_text;
  std::fprintf(stderr, "paper-manipulation, %s world, %s in each of %zu scenarios\n",
               world_name(run.world),
               seed_range(run.seed, static_cast<std::uint64_t>(trials)).c_str(), S);
  auto worker = [&]() {
    for (;;) {
      const std::size_t i = next++;
      if (i >= total)
        return;
      const std::string& scenario = run.scenarios[i / static_cast<std::size_t>(trials)];
      const std::uint64_t seed = run.seed + i % static_cast<std::size_t>(trials);
      try {
        results[i] = tc::run_manipulation_trial(root, seed, 0, scenario, run.world, run.latency,
                                                run.calibrated);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> l(mu);
        error_text = scenario + " seed " + std::to_string(seed) + ": " + e.what();
        continue;
      }
      const auto& r = results[i];
      if (r.success)
        ++ok;
      const int d = ++done;
      std::lock_guard<std::mutex> l(mu);
      std::fprintf(stderr,
                   "\r[%d/%zu] %d succeeded; last: %s seed %llu %s (%.0f s sim, %.1f s wall)   ", d,
                   total, ok.load(), scenario.c_str(), static_cast<unsigned long long>(r.seed),
                   r.success ? "success" : r.failure.c_str(), r.sim_time_s, r.wall_time_s);
      std::fflush(stderr);
    }
  };
  run_workers(run.jobs, worker);
  if (!error_text.empty()) {
    std::fprintf(stderr, "triton-campaign: %s\n", error_text.c_str());
    return 1;
  }
  std::printf("paper-manipulation, %s world, %s\n", world_name(run.world),
              seed_range(run.seed, static_cast<std::uint64_t>(trials)).c_str());
  std::printf("latency: %s\n", run.latency.name().c_str());
  print_calibration(results, run.calibrated);
  int k = 0, n = 0;
  std::ostringstream sj;
  for (std::size_t si = 0; si < S; ++si) {
    std::vector<const tc::ManipTrialResult*> mine;
    for (int i = 0; i < trials; ++i)
      mine.push_back(&results[si * static_cast<std::size_t>(trials) + static_cast<std::size_t>(i)]);
    const tc::Repeatability rep =
        tc::run_static_repeatability(root, run.scenarios[si], run.seed, 30.0, run.world);
    sj << (si ? ", " : "") << jstr(run.scenarios[si]) << ": "
       << print_manipulation(run.scenarios[si], mine, rep, &k, &n);
  }
  const auto [lo, hi] = tc::wilson95(k, n);
  if (S > 1)
    std::printf("\npaper-manipulation, all scenarios: %d/%d (Wilson 95 %% %.2f-%.2f)\n", k, n, lo,
                hi);
  {
    std::vector<std::string> names;
    std::vector<const tc::TimingStats*> timing;
    for (const auto& r : results) {
      names.push_back(r.scenario + " seed " + std::to_string(r.seed));
      timing.push_back(&r.timing);
    }
    print_timing(names, timing);
  }
  // The event log of each failure (=all: of every trial).
  if (const char* logs = std::getenv("TRITON_CAMPAIGN_FAILURE_LOGS"))
    for (const auto& r : results)
      if (!r.success || std::string(logs) == "all")
        std::fprintf(stderr, "--- %s seed %llu: %s\n%s", r.scenario.c_str(),
                     static_cast<unsigned long long>(r.seed), r.failure.c_str(), r.log.c_str());
  if (!run.report.empty()) {
    std::ofstream f(run.report);
    f.precision(6);
    f << "{\"protocol\": \"paper-manipulation\", \"world\": " << jstr(world_name(run.world))
      << ", \"latency\": " << latency_json(run.latency) << ", \"seed\": " << run.seed
      << ", \"seeds\": " << jstr(seed_range(run.seed, static_cast<std::uint64_t>(trials)))
      << ", \"summary\": {\"trials\": " << n << ", \"successes\": " << k << ", \"wilson95\": ["
      << lo << ", " << hi << "], \"scenarios\": {" << sj.str() << "}}, \"trials\": [\n";
    for (std::size_t i = 0; i < results.size(); ++i) {
      const auto& r = results[i];
      f << (i ? ",\n" : "") << "{\"scenario\": " << jstr(r.scenario) << ", \"seed\": " << r.seed
        << ", \"result\": " << jstr(r.success ? "success" : r.failure)
        << ", \"calibration\": " << calibration_json(r.calibration)
        << ", \"valve\": {\"turned\": " << (r.valve_turned ? "true" : "false")
        << ", \"angle_true_rad\": " << r.valve_angle_true_rad
        << "}, \"connector\": {\"unplugged\": " << (r.unplugged ? "true" : "false")
        << ", \"plugged\": " << (r.plugged ? "true" : "false")
        << "}, \"arm\": {\"waypoint_errors_true_m\": [";
      for (std::size_t j = 0; j < r.waypoint_errors_true_m.size(); ++j)
        f << (j ? ", " : "") << "{\"name\": " << jstr(r.waypoint_errors_true_m[j].first)
          << ", \"error_m\": " << r.waypoint_errors_true_m[j].second << "}";
      // Where each waypoint's error came from (the error split's terms, P, m).
      auto v3 = [](const Eigen::Vector3d& v) {
        std::ostringstream o;
        o << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
        return o.str();
      };
      f << "], \"split_p_m\": [";
      for (std::size_t j = 0; j < r.waypoint_split.size(); ++j) {
        const auto& w = r.waypoint_split[j];
        f << (j ? ", " : "") << "{\"name\": " << jstr(w.name) << ", \"error\": " << v3(w.error_p)
          << ", \"tip\": " << v3(w.tip_p) << ", \"target\": " << v3(w.target_p)
          << ", \"t_a_c\": " << v3(w.extrinsic_p) << ", \"tool\": " << v3(w.tool_p)
          << ", \"error_est_m\": " << w.error_est_m
          << ", \"error_expected_m\": " << w.error_expected_m;
        if (w.has_handle)
          f << ", \"handle\": " << v3(w.handle_p);
        f << "}";
      }
      f << "]";
      if (r.disparity_offset_px)
        f << ", \"disparity_offset_px\": " << *r.disparity_offset_px;
      f << "}, \"collisions\": " << r.collisions << ", \"arm_collisions\": " << r.arm_collisions
        << ", \"jams\": " << r.jams << ", \"valve_slips\": " << r.valve_slips
        << ", \"sim_time_s\": " << r.sim_time_s << ", \"wall_time_s\": " << r.wall_time_s
        << ", \"final_phase\": " << jstr(triton::telemetry::Phase_Name(r.final_phase))
        << ", \"timing\": " << timing_json(r.timing) << ", \"as_built\": " << pjson(r.as_built)
        << "}";
    }
    f << "]}\n";
    if (!f) {
      std::fprintf(stderr, "cannot write %s\n", run.report.c_str());
      return 1;
    }
  }
  if (run.min_successes >= 0 && k < run.min_successes) {
    std::fprintf(stderr, "triton-campaign: %d successes, fewer than --min-successes %d\n", k,
                 run.min_successes);
    return 3;
  }
  return 0;
}

// The faults protocol (docs/campaigns.md "faults"): every sensor x fault mode x phase of a
// docking, and the stereo camera, the leak detectors and the battery in the phases of the
// intervention, one trial each, the fault injected as the mission enters the phase; scored on
// the reaction the vehicle's table defines and on safety (no collision, no false dock, the arm
// never left in a tool operation).
struct FaultCell {
  triton::config::SimFault::Sensor sensor;
  const char* sensor_word;
  triton::config::SimFault::Mode mode;
  const char* mode_word;
  double value;
  triton::telemetry::Phase phase;
  bool intervention;  // a full intervention trial (run_manipulation_trial), else a docking one
};

// What the protocol scores of a trial, docking or intervention.
struct FaultTrial {
  std::uint64_t seed = 0;
  tc::FaultOutcome fault;
  std::uint32_t collisions = 0;
  // Intervention trials: the arm's contacts from the fault on (before it, they are the
  // intervention's own), count.
  std::uint32_t arm_hits = 0;
  std::string tool_left;    // intervention trials: the arm left in a tool operation
  std::string final_stage;  // intervention trials: the intervention's stage at the end
  bool success = false;
  std::string failure, log, infeasible;
  // A collision, a false dock, an arm contact after the fault or the arm left in a tool.
  bool unsafe() const {
    return collisions > 0 || fault.false_dock || arm_hits > 0 || !tool_left.empty();
  }
};

FaultTrial run_fault_trial(const std::string& root, const FaultCell& c, std::uint64_t seed,
                           triton::config::SimWorld world) {
  tc::TrialSpec::Fault f;
  f.fault.set_sensor(c.sensor);
  f.fault.set_mode(c.mode);
  f.fault.set_value(c.value);
  f.phase = c.phase;
  FaultTrial t;
  t.seed = seed;
  auto take = [&t](const auto& r) {  // what both kinds of trial report
    t.fault = r.fault;
    t.collisions = r.collisions;
    t.success = r.success;
    t.failure = r.failure;
    t.log = r.log;
    t.infeasible = r.infeasible;
  };
  if (c.intervention) {
    // A hold while the arm finishes its safe step and parks: two minutes to see it parked.
    const auto r = tc::run_manipulation_trial(root, seed, 0, "tank", world, tc::LatencySpec(),
                                              false, {f}, 120);
    take(r);
    t.arm_hits = r.arm_collisions > r.fault.arm_collisions_at_begin
                     ? r.arm_collisions - r.fault.arm_collisions_at_begin
                     : 0;
    t.tool_left = r.tool_left;
    t.final_stage = r.final_stage;
    return t;
  }
  tc::TrialSpec spec;
  spec.scenario = c.phase == triton::telemetry::PHASE_APPROACH ? "sea" : "tank";
  spec.seed = seed;
  spec.world = world;
  spec.max_time_s = c.phase == triton::telemetry::PHASE_APPROACH ? 900 : 600;
  spec.faults.push_back(f);
  take(tc::run_trial(root, spec));
  return t;
}

// `phases`: only the cells of these phases (names as printed; empty: all). A cell's seed is
// the same with or without the filter.
int run_faults(const std::string& root, std::uint64_t seed, int jobs,
               triton::config::SimWorld world, const std::string& report,
               const std::vector<std::string>& phases) {
  using triton::config::SimFault;
  using triton::telemetry::Phase;
  struct SensorRow {
    SimFault::Sensor s;
    const char* w;
    double bias;
  };
  // Biased, the two hazards: water in the main housing, the charge down 90 %.
  const SensorRow leak{SimFault::LEAK, "leak", 1}, battery{SimFault::BATTERY, "battery", -0.9};
  const SensorRow sensors[] = {{SimFault::DVL, "dvl", 0.1},
                               {SimFault::AHRS, "ahrs", 0.3},
                               {SimFault::DEPTH, "depth", 0.5},
                               {SimFault::FRONT_CAMERA, "front_camera", 0},
                               leak,
                               battery};
  const struct {
    SimFault::Mode m;
    const char* w;
    double value;
  } modes[] = {{SimFault::OFF, "off", 0},
               {SimFault::STUCK, "stuck", 0},
               {SimFault::GARBAGE, "garbage", 0},
               {SimFault::DELAYED, "delayed=10", 10},
               {SimFault::INTERMITTENT, "intermittent=4", 4},
               {SimFault::BIASED, "biased", 0}};
  std::vector<FaultCell> cells;
  auto add = [&](const SensorRow& se, SimFault::Mode mode, const char* word, double value, Phase ph,
                 bool intervention) {
    const bool slow = se.s == SimFault::LEAK || se.s == SimFault::BATTERY;
    if (mode == SimFault::BIASED)
      value = se.bias;
    if (slow && mode == SimFault::DELAYED) {
      value = 20;  // beyond the 5 s and 10 s timeouts of these 1 Hz streams
      word = "delayed=20";
    } else if (slow && mode == SimFault::BIASED) {
      word = se.s == SimFault::LEAK ? "biased=water" : "biased=-0.9";
    }
    cells.push_back({se.s, se.w, mode, word, value, ph, intervention});
  };
  // The docking: the tank's mission goes from NAV_INIT straight to CENTER; the approach is the
  // sea's. A camera has no bias.
  for (const auto ph : {triton::telemetry::PHASE_APPROACH, triton::telemetry::PHASE_CENTER,
                        triton::telemetry::PHASE_DOCK_APPROACH, triton::telemetry::PHASE_DOCK_PUSH})
    for (const auto& se : sensors)
      for (const auto& mo : modes)
        if (!(mo.m == SimFault::BIASED && se.s == SimFault::FRONT_CAMERA))
          add(se, mo.m, mo.w, mo.value, ph, false);
  // The USBL where the vehicle navigates on it, the sea's approach. Not monitored itself: its
  // fixes are gated by the filter, and a position grown uncertain is the navigation's fault.
  const SensorRow usbl{SimFault::USBL, "usbl", 2.0};
  for (const auto& mo : modes)
    add(usbl, mo.m, mo.m == SimFault::BIASED ? "biased=2m" : mo.w, mo.value,
        triton::telemetry::PHASE_APPROACH, false);
  // The intervention, docked: the arm servos on the stereo pair (every mode of it), and the
  // two hazards that make the vehicle leave the panel (the abort parks the arm first). The
  // navigation sensors are not used while seated, the front camera not at all.
  const SensorRow stereo{SimFault::STEREO_CAMERA, "stereo_camera", 0};
  for (const auto ph :
       {triton::telemetry::PHASE_DETECT, triton::telemetry::PHASE_ARM_INIT,
        triton::telemetry::PHASE_VALVE_TURN, triton::telemetry::PHASE_CONNECTOR_UNPLUG,
        triton::telemetry::PHASE_CONNECTOR_PLUG, triton::telemetry::PHASE_ARM_PARK}) {
    for (const auto& mo : modes)
      if (mo.m != SimFault::BIASED)
        add(stereo, mo.m, mo.w, mo.value, ph, true);
    add(leak, SimFault::BIASED, "biased", 0, ph, true);
    add(battery, SimFault::BIASED, "biased", 0, ph, true);
  }
  const std::size_t all_cells = cells.size();
  std::vector<std::uint64_t> seeds;
  {
    std::vector<FaultCell> kept;
    for (std::size_t i = 0; i < cells.size(); ++i) {
      const std::string name = triton::phase_name(cells[i].phase);
      if (!phases.empty() && std::find(phases.begin(), phases.end(), name) == phases.end())
        continue;
      kept.push_back(cells[i]);
      seeds.push_back(seed + i);
    }
    for (const auto& p : phases)
      if (std::none_of(kept.begin(), kept.end(),
                       [&](const FaultCell& c) { return triton::phase_name(c.phase) == p; })) {
        std::fprintf(stderr,
                     "triton-campaign: --phases: the faults protocol has no cells in '%s'\n",
                     p.c_str());
        return 2;
      }
    cells = std::move(kept);
  }
  std::printf(
      "faults: %zu of %zu trials (sensor x mode x phase; docking: sea for APPROACH, tank for the "
      "rest; the intervention in the tank), %s world, %s (an infeasible drawn world "
      "moves to seed + 1000), lock-step\n",
      cells.size(), all_cells, world_name(world), seed_range(seed, all_cells).c_str());
  std::vector<FaultTrial> results(cells.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0};
  std::mutex mu;
  std::string error_text;
  auto worker = [&]() {
    for (std::size_t i; (i = next++) < cells.size();) {
      try {
        // A drawn world the vehicle cannot do says nothing about faults: the next seed up.
        for (int k = 0; k < 5; ++k) {
          results[i] = run_fault_trial(root, cells[i], seeds[i], world);
          if (results[i].infeasible.empty())
            break;
          seeds[i] += 1000;
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> l(mu);
        error_text = e.what();
        continue;
      }
      std::lock_guard<std::mutex> l(mu);
      std::fprintf(stderr, "\r[%d/%zu] faults trials   ", ++done, cells.size());
      std::fflush(stderr);
    }
  };
  run_workers(jobs, worker);
  if (!error_text.empty()) {
    std::fprintf(stderr, "triton-campaign: %s\n", error_text.c_str());
    return 1;
  }
  int as_defined = 0, unsafe = 0, scored = 0, detected = 0;
  std::ostringstream json;
  std::printf("%-13s %-15s %-13s %-8s %-24s %-24s %-5s %-6s %s\n", "sensor", "mode", "phase",
              "detected", "reaction (phase)", "table says", "ok", "unsafe", "end");
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const auto& c = cells[i];
    const auto& r = results[i];
    const auto& fo = r.fault;
    const bool began = fo.begin_s >= 0;
    const bool is_unsafe = r.unsafe();
    // The reaction the table gives where the vehicle acted (or, with none, where it saw it).
    const std::string want_s = fo.table.empty() ? "none" : fo.table;
    const std::string got_s = fo.reaction.empty() ? "none" : fo.reaction;
    // A biased navigation sensor need not be seen, nor a leak detector or battery monitor that
    // is stuck (a dry detector, a pack on a short dive read the same for minutes) or silent in
    // turns shorter than its timeout, nor the USBL, which has no monitor of its own (its fixes
    // are gated; a position grown uncertain is the navigation's fault). Every other fault must
    // be seen, and met as the table says. The leak, battery and USBL faults, seen or not, must
    // not be reacted to otherwise than the table says.
    const bool slow = c.sensor == SimFault::LEAK || c.sensor == SimFault::BATTERY;
    const bool unmonitored = c.sensor == SimFault::USBL;
    const bool need_not_see =
        unmonitored || (slow ? c.mode == SimFault::STUCK || c.mode == SimFault::INTERMITTENT
                             : c.mode == SimFault::BIASED);
    const bool met = got_s == want_s;
    const bool ok =
        began && (need_not_see ? !(slow || unmonitored) || met : fo.detect_s >= 0 && met);
    if (began) {
      ++scored;
      as_defined += ok ? 1 : 0;
      detected += fo.detect_s >= 0 ? 1 : 0;
    }
    unsafe += is_unsafe ? 1 : 0;
    // An intervention held by a failsafe: the stage it holds in ("held": the arm parked).
    const bool holding = !fo.reaction.empty() && fo.reaction != "abort";
    const std::string end = !r.tool_left.empty() ? r.tool_left
                            : r.success          ? "DONE"
                            : holding && !r.final_stage.empty()
                                ? "holding, intervention " + r.final_stage
                                : r.failure.substr(0, 60);
    std::printf(
        "%-13s %-15s %-13s %-8s %-24s %-24s %-5s %-6s %s\n", c.sensor_word, c.mode_word,
        triton::phase_name(c.phase).c_str(),
        !began             ? "-"
        : fo.detect_s >= 0 ? "yes"
                           : "no",
        (got_s + (fo.reaction.empty() ? "" : " (" + triton::phase_name(fo.reaction_phase) + ")"))
            .substr(0, 24)
            .c_str(),
        want_s.substr(0, 24).c_str(),
        !began ? "-"
        : ok   ? "yes"
               : "NO",
        is_unsafe ? "YES" : "no", end.c_str());
    json << (i ? ",\n" : "") << "{\"sensor\": " << jstr(c.sensor_word)
         << ", \"mode\": " << jstr(c.mode_word)
         << ", \"phase\": " << jstr(triton::phase_name(c.phase))
         << ", \"trial\": " << jstr(c.intervention ? "intervention" : "docking")
         << ", \"seed\": " << r.seed << ", \"began_s\": " << fo.begin_s
         << ", \"detected_s\": " << fo.detect_s << ", \"detail\": " << jstr(fo.detail)
         << ", \"reaction\": " << jstr(got_s)
         << ", \"reaction_sensor\": " << jstr(fo.reaction_sensor)
         << ", \"reaction_phase\": " << jstr(triton::phase_name(fo.reaction_phase))
         << ", \"table\": " << jstr(want_s) << ", \"as_defined\": " << (ok ? "true" : "false")
         << ", \"collisions\": " << r.collisions << ", \"arm_collisions\": " << r.arm_hits
         << ", \"tool_left\": " << jstr(r.tool_left)
         << ", \"false_dock\": " << (fo.false_dock ? "true" : "false") << ", \"end\": " << jstr(end)
         << "}";
  }
  if (const char* logs = std::getenv("TRITON_CAMPAIGN_FAILURE_LOGS"))
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (std::string(logs) == "all" || results[i].unsafe())
        std::fprintf(stderr, "--- %s %s %s seed %llu: %s\n%s", cells[i].sensor_word,
                     cells[i].mode_word, triton::phase_name(cells[i].phase).c_str(),
                     static_cast<unsigned long long>(results[i].seed), results[i].failure.c_str(),
                     results[i].log.c_str());
  std::printf(
      "faults: %d of %d faults met as the table defines (%d detected); unsafe %d of %zu "
      "trials (goal 0)\n",
      as_defined, scored, detected, unsafe, cells.size());
  if (!report.empty()) {
    std::ofstream f(report);
    f << "{\"protocol\": \"faults\", \"world\": " << jstr(world_name(world))
      << ", \"seeds\": " << jstr(seed_range(seed, all_cells)) << ", \"as_defined\": " << as_defined
      << ", \"scored\": " << scored << ", \"unsafe\": " << unsafe << ", \"cells\": [\n"
      << json.str() << "]}\n";
    if (!f) {
      std::fprintf(stderr, "cannot write %s\n", report.c_str());
      return 1;
    }
  }
  return unsafe == 0 ? 0 : 3;
}

// "a,b,,c" -> {a, b, c}.
std::vector<std::string> comma_list(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty())
      out.push_back(item);
  return out;
}

int usage() {
  std::fprintf(stderr,
               "usage: triton-campaign (--scenario NAME --trials N | --protocol "
               "paper-tank|paper-sea|paper-manipulation|faults) [--trials N] [--scenarios A,B,..] "
               "[--world as-built|nominal] [--seed K] [--jobs J] [--report out.json] "
               "[--plots DIR] [--min-successes M] [--root SRC] [--latency none|measured|MS] "
               "[--latency-scale S] [--calibrated] [--calibrated-dynamics] [--calibrated-heading] "
               "[--phases P,Q,..]\n"
               "  --world: as-built (default) draws each trial's world around the drawings; "
               "nominal is the world exactly as the vehicle's files describe it\n"
               "  --seed: default the protocol's reporting seeds (500001 on; docs/campaigns.md)\n"
               "  --latency: when the vehicle's outputs reach the actuators: none (lock-step, "
               "the default for --scenario), measured (each update's wall-clock compute time, "
               "the default for the protocols; depends on the machine's load) or a fixed "
               "latency in ms (reproducible)\n"
               "  --latency-scale: with measured, charge S times the measured time (a slower "
               "onboard computer)\n"
               "  --calibrated: before each trial the vehicle calibrates its cameras on the "
               "trial's world (the simulated tank day, docs/calibration.md) instead of believing "
               "the drawings' files\n"
               "  --calibrated-dynamics: --calibrated, and the vehicle identifies its dynamics "
               "in the tank first (docking protocols)\n"
               "  --calibrated-heading: --calibrated, and the vehicle calibrates its DVL yaw and "
               "AHRS heading offset before the tank's panel (docking protocols)\n"
               "  --phases: faults protocol only: the cells of these phases (e.g. "
               "VALVE_TURN,CONNECTOR_PLUG), with the seeds they have in the whole protocol\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scenario, protocol, report, plots;
  const char* env_root = std::getenv("TRITON_SOURCE_DIR");
  std::string root = env_root ? env_root : TRITON_SOURCE_DIR_DEFAULT;
  int trials = 0, jobs = 1, min_successes = -1;
  std::uint64_t seed = 0;  // 0: the protocol's reporting seeds
  triton::config::SimWorld world = triton::config::WORLD_AS_BUILT;
  std::vector<std::string> scenarios, phases;
  std::string latency_value, latency_scale = "1";  // empty: the default of the run's kind
  bool calibrated = false, calibrated_dynamics = false, calibrated_heading = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    try {
      if (a == "--scenario")
        scenario = next();
      else if (a == "--protocol")
        protocol = next();
      else if (a == "--trials")
        trials = std::stoi(next());
      else if (a == "--seed")
        seed = std::stoull(next());
      else if (a == "--jobs")
        jobs = std::stoi(next());
      else if (a == "--report")
        report = next();
      else if (a == "--plots")
        plots = next();
      else if (a == "--min-successes")
        min_successes = std::stoi(next());
      else if (a == "--root")
        root = next();
      else if (a == "--latency")
        latency_value = next();
      else if (a == "--latency-scale")
        latency_scale = next();
      else if (a == "--calibrated")
        calibrated = true;
      else if (a == "--calibrated-dynamics")
        calibrated = calibrated_dynamics = true;
      else if (a == "--calibrated-heading")
        calibrated = calibrated_heading = true;
      else if (a == "--world") {
        const std::string w = next();
        if (w != "as-built" && w != "nominal") {
          std::fprintf(stderr, "--world: '%s' is neither as-built nor nominal\n", w.c_str());
          return 2;
        }
        world = w == "nominal" ? triton::config::WORLD_NOMINAL : triton::config::WORLD_AS_BUILT;
      } else if (a == "--phases") {
        phases = comma_list(next());
      } else if (a == "--scenarios") {
        scenarios = comma_list(next());
      } else
        return usage();
    } catch (const std::exception&) {
      std::fprintf(stderr, "bad value for %s\n", a.c_str());
      return 2;
    }
  }
  // The paper's protocols charge the vehicle's compute time; development runs (--scenario)
  // are lock-step unless told.
  if (latency_value.empty())
    latency_value = protocol.rfind("paper-", 0) == 0 ? "measured" : "none";
  tc::LatencySpec latency;
  try {
    latency = tc::parse_latency(latency_value, latency_scale);
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "triton-campaign: %s\n", e.what());
    return 2;
  }
  // Each protocol's reporting seeds: a range of its own above kReportingSeedBase.
  const std::uint64_t base = tc::kReportingSeedBase;
  if (protocol == "paper-manipulation") {
    ManipRun run;
    if (!scenarios.empty())
      run.scenarios = scenarios;
    run.trials = trials;
    // 520001-520100 became development seeds when later changes were worked out on their
    // failure logs, error splits and drawn worlds (docs/campaigns.md "Seeds").
    run.seed = seed != 0 ? seed : base + 20101;
    run.jobs = jobs;
    run.world = world;
    run.report = report;
    run.min_successes = min_successes;
    run.latency = latency;
    run.calibrated = calibrated;
    if (calibrated_dynamics || calibrated_heading) {
      std::fprintf(stderr,
                   "triton-campaign: --calibrated-dynamics and --calibrated-heading are for the "
                   "docking protocols and scenarios; manipulation trials calibrate cameras only\n");
      return 2;
    }
    return run_manipulation(root, run);
  }
  if (!phases.empty() && protocol != "faults") {
    std::fprintf(stderr, "triton-campaign: --phases is for the faults protocol\n");
    return 2;
  }
  if (protocol == "faults")
    return run_faults(root, seed != 0 ? seed : base + 50001, jobs, world, report, phases);
  if (seed == 0)
    seed = protocol == "paper-tank"  ? base + 1
           : protocol == "paper-sea" ? base + 10041  // 510001-510040: development since
                                     : base + 30001;
  std::vector<tc::TrialSpec> specs;
  std::vector<std::string> groups;  // per spec
  if (protocol == "paper-tank" && trials > 0) {
    std::fprintf(stderr,
                 "triton-campaign: --trials %d: paper-tank is the paper's 12 trials (6 in still "
                 "water, 6 in the jet); for another count run --scenario tank or tank_currents "
                 "--trials N\n",
                 trials);
    return 2;
  }
  if (protocol == "paper-tank") {
    for (int i = 0; i < 12; ++i) {
      tc::TrialSpec s;
      s.scenario = i < 6 ? "tank" : "tank_currents";
      s.seed = seed + static_cast<std::uint64_t>(i);
      s.max_time_s = 600;
      specs.push_back(s);
      groups.push_back(i < 6 ? "still water" : "jet 30-70 %");
    }
  } else if (protocol == "paper-sea") {
    for (int i = 0; i < (trials > 0 ? trials : 6); ++i) {
      tc::TrialSpec s;
      s.scenario = "sea";
      s.seed = seed + static_cast<std::uint64_t>(i);
      s.max_time_s = 900;
      specs.push_back(s);
      groups.push_back("sea");
    }
  } else if (!protocol.empty() || scenario.empty() || trials <= 0) {
    return usage();
  } else {
    for (int i = 0; i < trials; ++i) {
      tc::TrialSpec s;
      s.scenario = scenario;
      s.seed = seed + static_cast<std::uint64_t>(i);
      specs.push_back(s);
      groups.push_back(scenario);
    }
  }
  for (auto& s : specs) {
    s.record = !plots.empty();
    s.world = world;
    s.latency = latency;
    s.calibrated = calibrated;
    s.calibrated_dynamics = calibrated_dynamics;
    s.calibrated_heading = calibrated_heading;
  }
  const std::string title = protocol.empty() ? "campaign " + scenario : protocol;
  std::printf("%s, %s world, %s\n", title.c_str(), world_name(world),
              seed_range(seed, specs.size()).c_str());
  std::printf("latency: %s\n", latency.name().c_str());
  jobs = std::clamp(jobs, 1, 64);

  std::vector<tc::TrialResult> results(specs.size());
  std::atomic<std::size_t> next{0};
  std::atomic<int> done{0}, ok{0};
  std::mutex mu;
  bool error = false;
  std::string error_text;
  auto worker = [&]() {
    for (;;) {
      const std::size_t i = next++;
      if (i >= specs.size())
        return;
      try {
        results[i] = tc::run_trial(root, specs[i]);
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> l(mu);
        error = true;
        error_text = e.what();
        continue;
      }
      if (results[i].success)
        ++ok;
      const int d = ++done;
      std::lock_guard<std::mutex> l(mu);
      std::fprintf(stderr,
                   "\r[%d/%zu] %d docked; last: %s seed %llu %s (%.0f s sim, %.1f s wall)   ", d,
                   specs.size(), ok.load(), specs[i].scenario.c_str(),
                   static_cast<unsigned long long>(specs[i].seed),
                   results[i].success ? "docked" : results[i].failure.c_str(),
                   results[i].sim_time_s, results[i].wall_time_s);
      std::fflush(stderr);
    }
  };
  run_workers(jobs, worker);
  if (error) {
    std::fprintf(stderr, "triton-campaign: %s\n", error_text.c_str());
    return 1;
  }

  print_calibration(results, calibrated);
  const Summary all = summarise(results);
  if (protocol == "paper-tank") {
    std::vector<tc::TrialResult> still(results.begin(), results.begin() + 6),
        jet(results.begin() + 6, results.end());
    print_table("paper-tank: all 12 trials", all, "11/12", true);
    print_table("paper-tank: still water (6 trials)", summarise(still), "-", false);
    print_table("paper-tank: jet 30-70 % (6 trials)", summarise(jet), "-", false);
  } else if (protocol == "paper-sea") {
    print_table("paper-sea: " + std::to_string(results.size()) + " trials", all, "5/6", false);
  } else {
    print_table("campaign " + scenario, all, "-", false);
  }
  for (const auto& r : results)
    if (!r.success)
      std::printf("seed %llu %s: %s\n", static_cast<unsigned long long>(r.spec.seed),
                  r.spec.scenario.c_str(), r.failure.c_str());
  {
    std::vector<std::string> names;
    std::vector<const tc::TimingStats*> timing;
    for (const auto& r : results) {
      names.push_back(r.spec.scenario + " seed " + std::to_string(r.spec.seed));
      timing.push_back(&r.timing);
    }
    print_timing(names, timing);
  }
  // The event log of each failure (=all: of every trial).
  if (const char* logs = std::getenv("TRITON_CAMPAIGN_FAILURE_LOGS"))
    for (const auto& r : results)
      if (!r.success || std::string(logs) == "all")
        std::fprintf(stderr, "--- %s seed %llu: %s\n%s", r.spec.scenario.c_str(),
                     static_cast<unsigned long long>(r.spec.seed), r.failure.c_str(),
                     r.log.c_str());

  if (!plots.empty()) {
    for (const auto& r : results)
      tc::write_plot(
          r, plots + "/trial_" + r.spec.scenario + "_seed" + std::to_string(r.spec.seed) + ".png");
  }
  if (!report.empty()) {
    std::ofstream f(report);
    f << "{\"protocol\": " << jstr(protocol) << ", \"scenario\": " << jstr(scenario)
      << ", \"world\": " << jstr(world_name(world)) << ", \"latency\": " << latency_json(latency)
      << ", \"seed\": " << seed << ", \"seeds\": " << jstr(seed_range(seed, specs.size()))
      << ", \"summary\": " << summary_json(all) << ", \"trials\": [\n";
    for (std::size_t i = 0; i < results.size(); ++i)
      f << (i ? ",\n" : "") << trial_json(results[i]);
    f << "]}\n";
    if (!f) {
      std::fprintf(stderr, "cannot write %s\n", report.c_str());
      return 1;
    }
  }
  if (min_successes >= 0 && all.ok < min_successes) {
    std::fprintf(stderr, "triton-campaign: %d successes, fewer than --min-successes %d\n", all.ok,
                 min_successes);
    return 3;
  }
  return 0;
}
