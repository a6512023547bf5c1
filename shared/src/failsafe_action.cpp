#include "triton/failsafe_action.hpp"

namespace triton {

const char* to_string(FailsafeAction a) {
  switch (a) {
    case FailsafeAction::kNone:
      return "none";
    case FailsafeAction::kStayDockedHold:
      return "stay docked and hold";
    case FailsafeAction::kStopAndHold:
      return "stop and hold station";
    case FailsafeAction::kFinishSafePark:
      return "finish the safe part, park the arm, hold";
    case FailsafeAction::kAbort:
      return "abort (mission safe abort)";
  }
  return "?";
}

std::optional<FailsafeAction> failsafe_from_string(std::string_view text) {
  if (text.empty())
    return FailsafeAction::kNone;
  for (int i = 0; i < kFailsafeActionCount; ++i) {
    const auto a = static_cast<FailsafeAction>(i);
    if (text == to_string(a))
      return a;
  }
  return std::nullopt;
}

}  // namespace triton
