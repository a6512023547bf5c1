#include "targets.hpp"

#include <google/protobuf/stubs/logging.h>
#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>

#include "triton/acoustic/at_driver.hpp"
#include "triton/acoustic/modem.hpp"
#include "triton/config.hpp"
#include "triton/config/gateway.pb.h"
#include "triton/config/ground.pb.h"
#include "triton/config/vehicle.pb.h"
#include "triton/gateway/authority.hpp"
#include "triton/gateway/command_relay.hpp"
#ifdef TRITON_FUZZ_CONSOLE
#include "triton/ground/console_model.hpp"
#endif
#include "triton/mcap/mcap.hpp"
#include "triton/mission/executive.hpp"
#include "triton/mission_rules.hpp"
#include "triton/msg/command.hpp"
#include "triton/msg/topics.hpp"
#include "triton/perception/panel_detector.hpp"
#include "triton/telemetry.pb.h"

namespace triton::fuzz {
namespace {

std::string as_string(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

void require(bool ok, const std::string& what) {
  if (!ok)
    throw Violation(what);
}

// A file of this process for decoders that read files (MCAP, the camera YAML).
std::string scratch(const std::string& name, const std::string& bytes) {
  const std::string path = "/tmp/triton-fuzz-" + std::to_string(::getpid()) + "-" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << bytes;
  return path;
}

// ---- MCAP reader: every message it yields reads again at its location, the same.
std::string run_mcap(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch("in.mcap", as_string(data, size));
  std::unique_ptr<mcap::Reader> r;
  try {
    r = std::make_unique<mcap::Reader>(path);
  } catch (const std::runtime_error&) {
    return "refused";
  }
  std::vector<std::pair<mcap::Message, mcap::Location>> got;
  mcap::Message m;
  mcap::Location at;
  while (got.size() < 10000 && r->next(&m, &at))
    got.emplace_back(m, at);
  const std::string end = r->complete() ? "complete" : r->error().empty() ? "cut" : "bad";
  for (const auto& [want, loc] : got) {
    mcap::Message again;
    require(r->read(loc, &again),
            "a message next() gave does not read at its location: " + r->error());
    require(again.data == want.data && again.channel_id == want.channel_id &&
                again.log_time_ns == want.log_time_ns && again.sequence == want.sequence,
            "a message read at its location differs from the one next() gave");
  }
  return end + (got.empty() ? ", no messages" : ", messages");
}

std::vector<std::string> seeds_mcap() {
  const std::string path = "/tmp/triton-fuzz-" + std::to_string(::getpid()) + "-seed.mcap";
  {
    mcap::Writer::Options o;
    o.chunk_size = 256;
    o.sync = false;
    mcap::Writer w(path, o);
    // A schema of one small file (the full FileDescriptorSet of a telemetry type is ~10 kB).
    const auto nav = w.add_channel("tlm.ack", w.add_schema(cmd::Ack::descriptor()),
                                   {{"direction", "vehicle->surface"}});
    const auto raw = w.add_channel("raw", 0);
    for (int i = 0; i < 12; ++i) {
      cmd::Ack a;
      a.set_command_id("c-" + std::to_string(i));
      a.set_result(cmd::RESULT_DONE);
      w.write(i % 3 == 0 ? raw : nav, static_cast<std::uint64_t>(1000 + i), 7,
              a.SerializeAsString());
      if (i == 5)
        w.flush();
    }
  }
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string full = ss.str();
  return {full, full.substr(0, full.size() / 2)};
}

// ---- Config text: a ConfigError or a message that prints and parses back equal.
template <class T>
std::string parse_config(const std::string& text) {
  T msg;
  try {
    config::parse_text(text, "<fuzz>", &msg);
  } catch (const config::ConfigError&) {
    return "refused";
  }
  std::string printed;
  require(google::protobuf::TextFormat::PrintToString(msg, &printed), "config does not print");
  T again;
  try {
    config::parse_text(printed, "<fuzz printed>", &again);
  } catch (const config::ConfigError& e) {
    throw Violation(std::string("an accepted config, printed, is refused: ") + e.what());
  }
  require(google::protobuf::util::MessageDifferencer::Equals(msg, again),
          "an accepted config, printed and parsed again, differs");
  return "accepted";
}

std::string run_config(const std::uint8_t* data, std::size_t size) {
  const std::string text = as_string(data, size);
  return "gateway " + parse_config<config::GatewayConfig>(text) + ", vehicle " +
         parse_config<config::VehicleConfig>(text);
}

std::vector<std::string> seeds_config() {
  return {
      "vehicle_telemetry_connect: \"tcp://127.0.0.1:5600\"\nrequire_control: true\n"
      "record_flush_s: 0.5\nheartbeat { period_s: 0.5 }\n",
      "name: \"girona500\"\ncommand_bind: \"tcp://127.0.0.1:5610\"\n"};
}

// ---- Camera calibration YAML (OpenCV FileStorage, then our checks).
std::string run_camera_yaml(const std::uint8_t* data, std::size_t size) {
  const std::string path = scratch("camera.yaml", as_string(data, size));
  try {
    const auto cam = perception::load_camera_yaml(path);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c)
        require(std::isfinite(cam.k(r, c)), "an accepted camera matrix is not finite");
    }
    require(cam.k(0, 0) > 0 && cam.k(1, 1) > 0 && cam.width_px >= 0 && cam.height_px >= 0,
            "an accepted camera calibration has no usable focal length or size");
    return "accepted";
  } catch (const cv::Exception& e) {
    // The loader promises std::runtime_error naming the file, whatever OpenCV thinks of it.
    throw Violation(std::string("OpenCV's exception escaped the loader: ") + e.what());
  } catch (const std::runtime_error&) {
    return "refused";
  }
}

std::vector<std::string> seeds_camera_yaml() {
  return {
      "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
      "   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 320., 0., 500., 240., 0., 0., "
      "1. ]\ndistortion_coefficients: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n"
      "   data: [ 0.1, -0.2, 0., 0., 0. ]\n"};
}

// ---- Command frames at the gateway and the vehicle: the frame check, then what takes a
// command (the executive, the authority, the relay), whose answers must follow the rules.
std::string run_command(const std::uint8_t* data, std::size_t size) {
  if (size == 0)
    return "empty";
  // Byte 0 shapes the message: frame count (1-4) and whether the kind is right.
  const std::size_t count = 2 + (data[0] & 0x3) % 3;
  std::vector<zmq::message_t> frames;
  frames.emplace_back(std::string("client"));
  frames.emplace_back((data[0] & 0x4) != 0 ? std::string("xyz") : std::string("cmd"));
  frames.emplace_back(data + 1, size - 1);
  cmd::Command c;
  const std::string why = msg::check_command_frames(frames, count, &c);
  if (!why.empty()) {
    const cmd::Ack a = msg::malformed_command_ack(c, why, 1.7e9, "fuzz");
    require(a.result() == cmd::RESULT_DENIED && !a.reason().empty(),
            "a malformed command is not answered DENIED with a reason");
    return "malformed";
  }
  // The executive in the phase byte 1 picks, twice: the second is the duplicate.
  mission::ExecutiveConfig ec;
  ec.phases_driven = true;
  mission::Executive e(ec);
  const auto phase = static_cast<telemetry::Phase>(size > 1 ? data[1] % 17 : 0);
  cmd::Command start;
  start.set_issuer("setup");
  start.set_command_id("setup-1");
  start.mutable_start();
  if (phase != telemetry::PHASE_IDLE)
    e.handle(start, 1.0);
  if (phase == telemetry::PHASE_ABORT)
    e.abort(1.5, "fuzz");
  else if (phase != telemetry::PHASE_NAV_INIT && phase != telemetry::PHASE_IDLE)
    e.advance(phase, 1.5, "fuzz");
  const telemetry::MissionStatus before = e.update(2.0);
  const cmd::Ack first = e.handle(c, 2.0);
  const cmd::Ack again = e.handle(c, 2.5);
  require(first.result() != cmd::RESULT_UNSPECIFIED, "the executive gave no result");
  require(again.duplicate() && again.result() == first.result(),
          "a resend was not answered as the duplicate of the first");
  require(first.command_id() == c.command_id() && first.issuer() == c.issuer(),
          "an ack does not name its command");
  const bool took = first.result() == cmd::RESULT_ACCEPTED || first.result() == cmd::RESULT_DONE;
  if (c.has_start() || c.has_abort() || c.has_pause() || c.has_resume() || c.has_step()) {
    const Legality l = command_legality(c.action_case(), before);
    require(l.legal == took, "the console's rule table and the executive disagree on " +
                                 msg::action_name(c) + ": " + first.reason());
  }
  require(took || !first.reason().empty(), "a refusal without a reason");
  // The gateway: authority and the relay's bookkeeping.
  gateway::Authority auth({(data[0] & 0x8) != 0, 0});
  if (auto refusal = auth.check(c.issuer(), c, 3.0))
    require(!msg::is_final(cmd::RESULT_IN_PROGRESS) && refusal->result() != cmd::RESULT_UNSPECIFIED,
            "the authority answered without a result");
  gateway::CommandRelay relay({10, 4});
  if (!relay.admit("client", c, 3.0)) {
    relay.forwarded("client", c, 3.0);
    auto reply = relay.on_ack(first, 3.5);
    require(reply.has_value() && reply->client == "client",
            "the relay lost the ack of a forwarded command");
    require(relay.pending() == (msg::is_final(first.result()) ? 0U : 1U),
            "the relay keeps a command after its final ack");
  }
  return std::string("command ") + msg::action_name(c) + " -> " + msg::result_name(first.result());
}

std::vector<std::string> seeds_command() {
  std::vector<std::string> out;
  auto add = [&](std::uint8_t shape, int phase, cmd::Command c) {
    c.set_issuer("alice");
    c.set_command_id("alice-" + std::to_string(out.size() + 1));
    c.set_sequence(static_cast<std::uint32_t>(out.size() + 1));
    c.set_issued_s(1.7e9);
    out.push_back(std::string(1, static_cast<char>(shape)) +
                  std::string(1, static_cast<char>(phase)) + c.SerializeAsString());
  };
  cmd::Command c;
  c.mutable_start();
  add(1, telemetry::PHASE_IDLE, c);
  add(1, telemetry::PHASE_ABORT, c);
  c.Clear();
  c.mutable_pause();
  add(1, telemetry::PHASE_APPROACH, c);
  c.Clear();
  c.mutable_abort();
  add(1, 4, c);
  c.Clear();
  c.mutable_set_step_mode()->set_enabled(true);
  add(9, 3, c);
  c.Clear();
  c.mutable_set_panel_heading_prior()->set_yaw_w_p_rad(1.0);
  c.mutable_set_panel_heading_prior()->set_sigma_rad(0.1);
  add(1, 2, c);
  c.Clear();
  c.mutable_request_control();
  add(9, 1, c);
  return out;
}

#ifdef TRITON_FUZZ_CONSOLE
// ---- Telemetry at the console: a topic chosen by byte 0, the rest as its payload.
std::string run_console(const std::uint8_t* data, std::size_t size) {
  static const std::vector<std::string_view> topics = {
      msg::topics::kHeartbeat.name,   msg::topics::kMissionStatus.name,
      msg::topics::kNavState.name,    msg::topics::kPanelEstimate.name,
      msg::topics::kNavHealth.name,   msg::topics::kControlStatus.name,
      msg::topics::kArmState.name,    msg::topics::kDetection.name,
      msg::topics::kCameraFrame.name, msg::topics::kLinkStatus.name,
      msg::topics::kAck.name,         msg::topics::kAuthority.name,
      std::string_view("tlm.unknown")};
  if (size == 0)
    return "empty";
  static ground::ConsoleModel model(
      [] {
        config::GroundConfig g;
        g.set_missed_before_lost(4);
        g.set_connect_timeout_s(3);
        return g;
      }(),
      0.0);
  static double t = 0;
  t += 0.05;
  const auto topic = topics[data[0] % topics.size()];
  const std::uint64_t malformed = model.malformed();
  const bool taken =
      model.ingest(topic, std::string_view(reinterpret_cast<const char*>(data + 1), size - 1), t);
  model.tick(t);
  const bool known = topic != "tlm.unknown";
  require(taken || !known || model.malformed() == malformed + 1,
          "a refused message of a known topic was not counted malformed");
  require(!taken || model.malformed() == malformed, "a taken message was counted malformed");
  return std::string(topic) + (taken ? " taken" : " refused");
}

std::vector<std::string> seeds_console() {
  std::vector<std::string> out;
  telemetry::MissionStatus m;
  m.set_phase(telemetry::PHASE_DOCK_PUSH);
  m.set_controller("alice");
  m.add_events("CENTER -> DOCK_APPROACH: aligned");
  out.push_back(std::string(1, '\x01') + m.SerializeAsString());
  telemetry::NavState n;
  n.mutable_header()->set_stamp_s(12.5);
  out.push_back(std::string(1, '\x02') + n.SerializeAsString());
  cmd::Ack a;
  a.set_command_id("console-1");
  a.set_issuer("console");
  a.set_result(cmd::RESULT_DONE);
  out.push_back(std::string(1, '\x0a') + a.SerializeAsString());
  telemetry::Heartbeat hb;
  hb.set_process("triton-vehicle");
  hb.set_period_s(0.5);
  hb.set_state(telemetry::Heartbeat::STATE_OK);
  out.push_back(std::string(1, '\x00') + hb.SerializeAsString());
  return out;
}

#endif

// ---- The modem's AT answers, fed to the driver with a send outstanding.
std::string run_at(const std::uint8_t* data, std::size_t size) {
  acoustic::ModemDriver d(2);
  const std::string out = d.send(acoustic::Bytes{1, 2, 3, 4}, true, 0.0);
  require(!out.empty() && d.busy(0.0), "the driver did not take a send");
  const std::size_t cut = size == 0 ? 0 : data[0] % (size + 1);
  const auto first = d.feed(reinterpret_cast<const char*>(data), cut);
  const auto second = d.feed(reinterpret_cast<const char*>(data) + cut, size - cut);
  std::size_t received = 0;
  for (const auto* events : {&first, &second}) {
    for (const auto& e : *events) {
      if (e.kind == acoustic::ModemDriver::Event::Kind::kReceived) {
        ++received;
        require(e.payload.size() <= 64, "a received instant message over 64 bytes");
      }
    }
  }
  require(d.counts().received == received, "received events and the count disagree");
  d.busy(100.0);  // the answer timeout passes without a crash
  return std::string(received > 0 ? "received" : "nothing received") +
         (d.counts().malformed > 0 ? ", malformed lines" : "");
}

std::vector<std::string> seeds_at() {
  acoustic::RecvIm r;
  r.src = 2;
  r.dest = 1;
  r.duration_us = 41000;
  r.rssi_db = -50;
  r.integrity = 200;
  r.data = {'a', '\r', '\n', ',', 0, 0xFF, 7, 9};
  const std::string recv = acoustic::format_recvim(r) + "\r\n";
  return {"OK\r\n",
          "DELIVEREDIM,2\r\n",
          "FAILEDIM,2\r\n",
          "ERROR BUSY\r\n",
          recv,
          "OK\r\n" + recv + acoustic::format_deliveredim(2) + "\r\n"};
}

}  // namespace

const std::vector<Target>& targets() {
  static const std::vector<Target> all = {
      {"mcap", 16384, run_mcap, seeds_mcap},
      {"config", 1024, run_config, seeds_config},
      {"camera_yaml", 2048, run_camera_yaml, seeds_camera_yaml},
      {"command", 512, run_command, seeds_command},
#ifdef TRITON_FUZZ_CONSOLE
      {"console", 1024, run_console, seeds_console},
#endif
      {"at", 512, run_at, seeds_at},
  };
  return all;
}

void quiet_libraries() {
  google::protobuf::SetLogHandler(nullptr);
}

const Target* find_target(const std::string& name) {
  for (const auto& t : targets()) {
    if (name == t.name)
      return &t;
  }
  return nullptr;
}

}  // namespace triton::fuzz
