#pragma once
// Mobile base: non-RT, coarse motions that take seconds.
#include <cstdint>
#include <string_view>

#include "hal/lifecycle.hpp"
#include "hal/types.hpp"

namespace platehand::hal {

enum class BaseStatus : std::uint8_t { kOk, kUnknownWaypoint, kUnknownMarker, kFailed };

struct BasePoseEstimate {
  StreamHeader header;
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
  double position_sigma_m = 0.05;  // the base's own estimate of its uncertainty
};

class MobileBaseInterface : public LifecycleComponent {
 public:
  virtual BaseStatus go_to_waypoint(std::string_view waypoint_name) = 0;  // non-RT, blocking
  virtual BaseStatus dock_at_vl_marker(std::string_view marker_name) = 0;  // non-RT, blocking
  virtual BasePoseEstimate pose_estimate() const = 0;                    // non-RT
};

}  // namespace platehand::hal
