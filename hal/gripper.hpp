#pragma once
#include <cstdint>

#include "hal/lifecycle.hpp"
#include "hal/types.hpp"

namespace platehand::hal {

struct GripperCommand {
  StreamHeader header;
  double width_m = 0.0;
  double force_n = 20.0;
  double speed_mps = 0.05;
};

struct GripperState {
  StreamHeader header;
  double width_m = 0.0;
  bool grip_detected = false;
  bool busy = false;
  bool fault = false;
};

class GripperInterface : public LifecycleComponent {
 public:
  virtual ReturnType read(GripperState& state) noexcept = 0;          // RT
  virtual ReturnType write(const GripperCommand& command) noexcept = 0;  // RT
};

}  // namespace platehand::hal
