#include "drivers/onrobot/onrobot_codec.hpp"

#include <algorithm>
#include <cmath>

namespace platehand::drivers::onrobot {

namespace {
std::uint16_t tenths_of_mm(double m) noexcept {
  return static_cast<std::uint16_t>(std::lround(std::clamp(m, 0.0, 6.5) * 1e4));
}
double metres(std::uint16_t tenths) noexcept { return tenths * 1e-4; }
}  // namespace

const char* to_string(Model m) noexcept { return m == Model::kRg2 ? "rg2" : "2fg7"; }

const char* to_string(StatusError e) noexcept {
  switch (e) {
    case StatusError::kOk: return "ok";
    case StatusError::kWidthOutOfRange: return "width beyond the gripper's stroke";
    case StatusError::kBadStroke: return "minimum width above the maximum";
    case StatusError::kForceOutOfRange: return "force beyond the gripper's range";
  }
  return "unknown";
}

int status_block_start(Model m) noexcept { return m == Model::kRg2 ? rg2::kStatusBlockStart : fg7::kStatusBlockStart; }
int status_block_count(Model m) noexcept { return m == Model::kRg2 ? rg2::kStatusBlockCount : fg7::kStatusBlockCount; }

CommandRegisters encode_command(Model model, const hal::GripperCommand& c, double max_width_m) noexcept {
  CommandRegisters r;
  const double width = std::isfinite(c.width_m) ? std::clamp(c.width_m, 0.0, max_width_m) : 0.0;
  const double force = std::isfinite(c.force_n) ? c.force_n : 0.0;
  if (model == Model::kRg2) {
    r.values[rg2::kTargetForce] = static_cast<std::uint16_t>(std::lround(std::clamp(force, rg2::kMinForceN, rg2::kMaxForceN) * 10.0));
    r.values[rg2::kTargetWidth] = tenths_of_mm(width);
    r.values[rg2::kControl] = rg2::kControlGrip;
    r.count = 3;
  } else {
    r.values[fg7::kTargetWidth] = tenths_of_mm(width);
    r.values[fg7::kTargetForce] = static_cast<std::uint16_t>(std::lround(std::clamp(force, fg7::kMinForceN, fg7::kMaxForceN)));
    // The 2FG7's full speed is about 450 mm/s (assumed from the datasheet's class).
    const double speed = std::isfinite(c.speed_mps) ? c.speed_mps : 0.05;
    r.values[fg7::kTargetSpeed] = static_cast<std::uint16_t>(std::lround(std::clamp(speed / 0.45 * 100.0, 10.0, 100.0)));
    r.values[fg7::kCommand] = fg7::kCommandGripExternal;
    r.count = 4;
  }
  return r;
}

bool decode_command(Model model, const std::uint16_t* v, int count, hal::GripperCommand& out) noexcept {
  hal::GripperCommand c;
  if (model == Model::kRg2) {
    if (count < 3 || v[rg2::kTargetWidth] > 1100 || v[rg2::kTargetForce] > 400) return false;
    if (v[rg2::kControl] != rg2::kControlGrip && v[rg2::kControl] != rg2::kControlGripWithOffset) return false;
    c.width_m = metres(v[rg2::kTargetWidth]);
    c.force_n = v[rg2::kTargetForce] / 10.0;
    c.speed_mps = 0.1;  // the RG2 has no speed register: its own fixed speed
  } else {
    if (count < 4 || v[fg7::kTargetWidth] > 1000 || v[fg7::kTargetForce] > 140 || v[fg7::kTargetSpeed] > 100) return false;
    if (v[fg7::kCommand] != fg7::kCommandGripExternal) return false;
    c.width_m = metres(v[fg7::kTargetWidth]);
    c.force_n = v[fg7::kTargetForce];
    c.speed_mps = v[fg7::kTargetSpeed] / 100.0 * 0.45;
  }
  out = c;
  return true;
}

StatusError decode_status(Model model, const RegisterBlock& b, DeviceStatus& out) noexcept {
  DeviceStatus s;
  if (model == Model::kRg2) {
    const std::uint16_t status = b[rg2::kStatus - rg2::kStatusBlockStart];
    s.width_m = metres(b[rg2::kWidth - rg2::kStatusBlockStart]);
    if (s.width_m > rg2::kMaxWidthM + 0.005) return StatusError::kWidthOutOfRange;
    s.busy = (status & rg2::kStatusBusy) != 0;
    s.grip_detected = (status & rg2::kStatusGripDetected) != 0;
    s.safety_bits = static_cast<std::uint16_t>(status & rg2::kStatusSafetyMask);
    s.min_width_m = 0.0;
    s.max_width_m = rg2::kMaxWidthM;
  } else {
    auto at = [&](std::uint16_t reg) { return b[reg - fg7::kStatusBlockStart]; };
    s.min_width_m = metres(at(fg7::kMinExternalWidth));
    s.max_width_m = metres(at(fg7::kMaxExternalWidth));
    if (s.min_width_m > s.max_width_m) return StatusError::kBadStroke;
    s.width_m = metres(at(fg7::kExternalWidth));
    if (s.width_m > s.max_width_m + 0.005) return StatusError::kWidthOutOfRange;
    s.force_n = at(fg7::kForce);
    if (s.force_n > 2.0 * fg7::kMaxForceN) return StatusError::kForceOutOfRange;
    s.busy = (at(fg7::kStatus) & fg7::kStatusBusy) != 0;
    s.grip_detected = (at(fg7::kStatus) & fg7::kStatusGripDetected) != 0;
  }
  out = s;
  return StatusError::kOk;
}

RegisterBlock encode_status(Model model, const DeviceStatus& s) noexcept {
  RegisterBlock b{};
  if (model == Model::kRg2) {
    b[rg2::kWidth - rg2::kStatusBlockStart] = tenths_of_mm(s.width_m);
    b[rg2::kStatus - rg2::kStatusBlockStart] =
        static_cast<std::uint16_t>((s.busy ? rg2::kStatusBusy : 0) | (s.grip_detected ? rg2::kStatusGripDetected : 0) |
                                   (s.safety_bits & rg2::kStatusSafetyMask));
    b[rg2::kWidthWithOffset - rg2::kStatusBlockStart] = tenths_of_mm(s.width_m);
  } else {
    auto at = [&](std::uint16_t reg) -> std::uint16_t& { return b[reg - fg7::kStatusBlockStart]; };
    at(fg7::kStatus) = static_cast<std::uint16_t>((s.busy ? fg7::kStatusBusy : 0) | (s.grip_detected ? fg7::kStatusGripDetected : 0));
    at(fg7::kExternalWidth) = tenths_of_mm(s.width_m);
    at(fg7::kInternalWidth) = tenths_of_mm(s.width_m + 0.0175);  // fingertips' inner faces (assumed 17.5 mm apart more)
    at(fg7::kMinExternalWidth) = tenths_of_mm(s.min_width_m);
    at(fg7::kMaxExternalWidth) = tenths_of_mm(s.max_width_m);
    at(fg7::kMinInternalWidth) = tenths_of_mm(s.min_width_m + 0.0175);
    at(fg7::kMaxInternalWidth) = tenths_of_mm(s.max_width_m + 0.0175);
    at(fg7::kForce) = static_cast<std::uint16_t>(std::lround(std::clamp(s.force_n, 0.0, 280.0)));
  }
  return b;
}

}  // namespace platehand::drivers::onrobot
