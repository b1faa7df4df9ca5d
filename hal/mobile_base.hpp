#pragma once
// The mobile base: non-RT and asynchronous. A motion request starts a drive (SLAM
// navigation to a named waypoint, or docking at a VL marker) and returns at once;
// motion() reports progress until it ends. The base's pose estimate carries its own
// error bound (SLAM about +-50 mm, docked at a VL marker about +-10 mm, study 2.1).
#include <algorithm>
#include <array>
#include <cstdint>
#include <string_view>

#include <Eigen/Geometry>

#include "hal/lifecycle.hpp"
#include "hal/link_health.hpp"
#include "hal/types.hpp"

namespace platehand::hal {

enum class BaseMotionState : std::uint8_t { kIdle, kMoving, kArrived, kFailed };
enum class BaseRequestStatus : std::uint8_t { kAccepted, kUnknownWaypoint, kUnknownMarker, kBusy, kFailed };
const char* to_string(BaseMotionState state) noexcept;
const char* to_string(BaseRequestStatus status) noexcept;

struct BaseMotion {
  BaseMotionState state = BaseMotionState::kIdle;
  std::uint64_t request = 0;            // counts requests; motion() is about the newest
  std::int64_t expected_end_ns = 0;     // the base's estimate of its arrival, or when to look again (0: unknown)
  std::array<char, 120> failure{};      // kFailed: why, as the base said it (NUL-terminated; empty if it did not)
  void set_failure(std::string_view why) noexcept {
    const std::size_t n = std::min(why.size(), failure.size() - 1);
    for (std::size_t i = 0; i < n; ++i) failure[i] = why[i];
    failure[n] = '\0';
  }
  const char* failure_text() const noexcept { return failure.data(); }
};

struct BasePoseEstimate {
  StreamHeader header;
  Eigen::Isometry3d T_map_base = Eigen::Isometry3d::Identity();
  double position_error_bound_m = 0.05;  // the base's own bound on its position error
  bool docked = false;                   // at a VL marker
};

// The base's link as its driver measures it (the one rule of hal/link_health.hpp).
using BaseHealth = LinkHealth;

// The battery as the base last reported it. Nothing is assumed: `known` stays false until
// the base has reported a charge, and `reported_ns` says how old the report is.
struct BaseBattery {
  bool known = false;
  double charge_percent = 0.0;  // [0, 100]
  bool charging = false;        // on a charger now
  std::int64_t reported_ns = 0; // the driver's clock when the report arrived
};

class MobileBaseInterface : public LifecycleComponent {
 public:
  virtual BaseRequestStatus navigate_to(std::string_view waypoint_name) = 0;  // non-RT
  virtual BaseRequestStatus dock_at(std::string_view vl_marker_name) = 0;     // non-RT
  virtual BaseMotion motion() = 0;                                           // non-RT
  virtual BasePoseEstimate pose_estimate() = 0;                              // non-RT
  // Non-RT, on the caller's thread (the executor's). Between motions a driver over a
  // network asks the base for its status when it has been quiet for a while, so an idle
  // base is watched too; it never blocks longer than one request's timeout.
  virtual BaseHealth health() = 0;
  // Non-RT, any thread: the base's last battery report, with no I/O of its own (the
  // driver keeps it from the status it reads anyway).
  virtual BaseBattery battery() = 0;
};

}  // namespace platehand::hal
