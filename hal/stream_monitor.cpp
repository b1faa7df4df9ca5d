#include "hal/stream_monitor.hpp"

#include "hal/arm.hpp"

namespace platehand::hal {

const char* to_string(SampleFreshness freshness) noexcept {
  switch (freshness) {
    case SampleFreshness::kFresh: return "fresh";
    case SampleFreshness::kRepeated: return "repeated";
    case SampleFreshness::kStale: return "stale";
    case SampleFreshness::kNeverReceived: return "never_received";
    case SampleFreshness::kOutOfOrder: return "out_of_order";
  }
  return "?";
}

const char* to_string(ArmMode mode) noexcept {
  switch (mode) {
    case ArmMode::kIdle: return "idle";
    case ArmMode::kPosition: return "position";
    case ArmMode::kImpedance: return "impedance";
  }
  return "?";
}

SampleFreshness StreamMonitor::check(const StreamHeader& header, std::int64_t now_ns) noexcept {
  if (header.sequence == 0) return SampleFreshness::kNeverReceived;
  if (header.sequence < last_sequence_) {
    ++out_of_order_count_;
    return SampleFreshness::kOutOfOrder;
  }
  if (header.sequence == last_sequence_) {
    if (now_ns - last_fresh_stamp_ns_ > max_age_ns_) {
      ++stale_count_;
      return SampleFreshness::kStale;
    }
    ++repeated_count_;
    return SampleFreshness::kRepeated;
  }
  last_sequence_ = header.sequence;
  last_fresh_stamp_ns_ = header.stamp_ns;
  if (now_ns - header.stamp_ns > max_age_ns_) {
    ++stale_count_;
    return SampleFreshness::kStale;
  }
  return SampleFreshness::kFresh;
}

}  // namespace platehand::hal

#include "hal/gripper.hpp"

namespace platehand::hal {

const char* to_string(GripperFault fault) noexcept {
  switch (fault) {
    case GripperFault::kNone: return "none";
    case GripperFault::kDeviceFault: return "device_fault";
    case GripperFault::kHeartbeatLost: return "heartbeat_lost";
    case GripperFault::kUnexpectedNmtState: return "unexpected_nmt_state";
    case GripperFault::kBusOff: return "bus_off";
    case GripperFault::kSafety: return "safety";
    case GripperFault::kConnectionLost: return "connection_lost";
    case GripperFault::kTimeout: return "timeout";
    case GripperFault::kDeviceException: return "device_exception";
  }
  return "?";
}

}  // namespace platehand::hal
