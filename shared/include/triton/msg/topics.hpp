// Every topic of the system, declared once, with the message type it carries.
// The wire layout (topic frame + payload frame) is in docs/protocol.md.
#pragma once

#include <string_view>

#include "triton/command.pb.h"
#include "triton/hw.pb.h"
#include "triton/telemetry.pb.h"

namespace triton::msg {

// A topic name bound to its message type, so publish/subscribe type-check.
template <class T>
struct Topic {
  using Message = T;
  std::string_view name;
};

namespace topics {

// --- Hardware interface (vehicle <-> sensors/actuators, real or simulated) ---
inline constexpr Topic<hw::DvlVelocity> kDvl{"hw.dvl"};
inline constexpr Topic<hw::AhrsAttitude> kAhrs{"hw.ahrs"};
inline constexpr Topic<hw::Depth> kDepth{"hw.depth"};
inline constexpr Topic<hw::LeakStatus> kLeak{"hw.leak"};
inline constexpr Topic<hw::BatteryStatus> kBattery{"hw.battery"};
inline constexpr Topic<hw::UsblFix> kUsbl{"hw.usbl"};
inline constexpr Topic<hw::CameraImage> kCameraImage{"hw.camera"};
inline constexpr Topic<hw::ArmJointState> kArmJoints{"hw.arm_joints"};
inline constexpr Topic<hw::ArmMotorCurrents> kArmCurrents{"hw.arm_currents"};
inline constexpr Topic<hw::ThrusterSetpoints> kThrusters{"hw.thrusters"};
inline constexpr Topic<hw::ArmJointVelocityCommand> kArmVelocity{"hw.arm_qdot"};
inline constexpr Topic<hw::GripperCommand> kGripper{"hw.gripper"};
inline constexpr Topic<hw::SimClock> kClock{"hw.clock"};

// --- Telemetry (vehicle and surface processes -> surface clients) ---
inline constexpr Topic<telemetry::Heartbeat> kHeartbeat{"tlm.heartbeat"};
inline constexpr Topic<telemetry::MissionStatus> kMissionStatus{"tlm.mission"};
inline constexpr Topic<telemetry::NavState> kNavState{"tlm.nav"};
inline constexpr Topic<telemetry::PanelEstimate> kPanelEstimate{"tlm.panel"};
inline constexpr Topic<telemetry::NavHealth> kNavHealth{"tlm.nav_health"};
inline constexpr Topic<telemetry::ControlStatus> kControlStatus{"tlm.control"};
inline constexpr Topic<telemetry::ArmState> kArmState{"tlm.arm"};
inline constexpr Topic<telemetry::DetectionReport> kDetection{"tlm.detection"};
inline constexpr Topic<telemetry::CameraFrame> kCameraFrame{"tlm.camera"};
inline constexpr Topic<telemetry::LinkStatus> kLinkStatus{"tlm.link"};
// Every ack of the vehicle, published by the gateway for watchers (the issuer
// also gets it directly on its command socket).
inline constexpr Topic<cmd::Ack> kAck{"tlm.ack"};
// Who holds command authority at the gateway (on change and every heartbeat period).
inline constexpr Topic<cmd::ControlState> kAuthority{"tlm.authority"};

}  // namespace topics

// Kinds of the first frame on the command sockets (DEALER <-> ROUTER).
namespace kinds {
inline constexpr std::string_view kCommand{"cmd"};
inline constexpr std::string_view kAck{"ack"};
}  // namespace kinds

}  // namespace triton::msg
