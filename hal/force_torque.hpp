#pragma once
// Force/torque sensor stream: one wrench sample per RT cycle, in the sensor's own frame.
// Lifecycle (see lifecycle.hpp): configured = the device answered its identity queries;
// active = the device streams and read() returns the newest complete sample.
#include <cstdint>

#include "hal/lifecycle.hpp"
#include "hal/types.hpp"

namespace platehand::hal {

// Status bits of a sample. Overload bits are the device's own, per axis.
struct ForceTorqueStatus {
  std::uint8_t overload_axes = 0;  // bit i set: axis i (Fx Fy Fz Tx Ty Tz) is over range
  bool bus_fault = false;          // the transport under the device is faulted (bus-off, socket error)
  bool device_fault = false;       // the device reported or caused an error (bad reply, lost stream)
  bool any() const noexcept { return overload_axes != 0 || bus_fault || device_fault; }
};

struct ForceTorqueState {
  StreamHeader header;                      // sequence advances once per complete sample
  Vector6d wrench_sensor = Vector6d::Zero();  // [f (N); tau (N m)] in the sensor frame
  ForceTorqueStatus status;
};

class ForceTorqueInterface : public LifecycleComponent {
 public:
  // RT. The newest complete sample; the previous one (same sequence) when nothing new
  // arrived, so a stream that stops shows up as stale in the StreamMonitor.
  [[nodiscard]] virtual ReturnType read(const CycleInfo& cycle, ForceTorqueState& state) noexcept = 0;
  // RT, non-blocking: zero the reading now (the load at this moment becomes the offset).
  // Takes effect within a few samples; kError when the request could not be sent.
  [[nodiscard]] virtual ReturnType request_bias() noexcept = 0;
};

}  // namespace platehand::hal
