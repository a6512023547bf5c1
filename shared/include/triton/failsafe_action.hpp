// The link-loss failsafe actions (the vehicle's per-phase table is link::failsafe_for,
// docs/acoustic.md "Link-loss failsafe"). Shared because both ends name them: the vehicle
// reports the one in force in MissionStatus.failsafe (as to_string's text), and the
// acoustic status frame carries it as a 3-bit code (the enum's value) in its health byte.
#pragma once

#include <optional>
#include <string_view>

namespace triton {

enum class FailsafeAction {
  kNone = 0,            // not triggered, or nothing to do (idle, done, aborted)
  kStayDockedHold = 1,  // docked: keep the push, hold the seat, wait for the link
  kStopAndHold = 2,     // moving (approach, centring, docking approach): stop, hold station
  kFinishSafePark = 3,  // manipulating: finish the current safe step, then park the arm and hold
  kAbort = 4,           // before docking or when holding is unsafe: the mission's safe abort
};
inline constexpr int kFailsafeActionCount = 5;

// "none", "stay docked and hold", "stop and hold station",
// "finish the safe part, park the arm, hold", "abort (mission safe abort)".
const char* to_string(FailsafeAction a);
// The action a MissionStatus.failsafe text names: "" -> kNone, unknown text -> nullopt.
std::optional<FailsafeAction> failsafe_from_string(std::string_view text);

}  // namespace triton
