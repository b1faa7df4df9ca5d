#pragma once
// One touch (study section 2.4.3): position move to a standoff, switch to impedance,
// approach along a direction at a set speed until contact or maximum travel, record the
// contact, retract in position control. A pure step(memory, inputs) -> (memory, outputs)
// over an enum-class state and a transition table; RT and allocation-free.
#include <array>
#include <cstdint>
#include <utility>

#include "fsm/contact_detector.hpp"
#include "geometry/trajectory.hpp"
#include "hal/arm.hpp"
#include "hal/stream_monitor.hpp"

namespace platehand::fsm {

enum class TouchState : std::uint8_t { kIdle, kMoveToStandoff, kSettle, kApproach, kRetract, kDone, kFailed };
inline constexpr std::size_t kTouchStateCount = 7;
// The tables are sized by these counts: a new enumerator must change them too.
static_assert(static_cast<std::size_t>(TouchState::kFailed) + 1 == kTouchStateCount, "kTouchStateCount is stale");

// What happened this cycle, classified from the inputs before the table is consulted.
enum class TouchEvent : std::uint8_t {
  kTick,            // nothing notable
  kStart,
  kAbort,
  kStaleStream,
  kMotionDone,      // position move / settle time finished
  kContact,
  kMiss,
  kForceLimit,
  kTimeout,
};
inline constexpr std::size_t kTouchEventCount = 9;
static_assert(static_cast<std::size_t>(TouchEvent::kTimeout) + 1 == kTouchEventCount, "kTouchEventCount is stale");

enum class TouchFailure : std::uint8_t { kNone, kMiss, kTimeout, kForceLimit, kStaleStream, kAborted, kBadRequest };

const char* to_string(TouchState state) noexcept;
const char* to_string(TouchEvent event) noexcept;
const char* to_string(TouchFailure failure) noexcept;

struct TouchRequest {
  Eigen::Isometry3d T_base_standoff = Eigen::Isometry3d::Identity();  // TCP pose before the approach
  Eigen::Vector3d approach_direction_base = -Eigen::Vector3d::UnitZ();
  double approach_speed_mps = 0.010;
  double max_travel_m = 0.020;
  double retract_distance_m = 0.015;       // back along -approach from the contact
};

struct TouchResult {
  TouchFailure failure = TouchFailure::kNone;
  bool has_contact = false;
  Eigen::Vector3d contact_point_base = Eigen::Vector3d::Zero();  // probe-sphere centre at contact
  Eigen::Vector3d approach_direction_base = Eigen::Vector3d::Zero();
  std::int64_t contact_stamp_ns = 0;
  std::int64_t detected_ns = 0;                                   // loop time when it was declared
  ContactVia via = ContactVia::kNone;
  double peak_force_n = 0.0;
};

// All the routine's state: copyable, fixed size.
struct TouchMemory {
  TouchState state = TouchState::kIdle;
  TouchRequest request;
  TouchParams params;
  geometry::CartesianSegment segment;
  std::int64_t phase_start_ns = 0;
  double phase_timeout_s = 0.0;
  Eigen::Isometry3d hold_pose = Eigen::Isometry3d::Identity();
  ContactDetector detector;
  TouchResult result;
};

struct TouchInputs {
  std::int64_t now_ns = 0;
  hal::ArmState arm;
  hal::Vector6d wrench_base = hal::Vector6d::Zero();  // measured external wrench on the TCP, arm base frame
  hal::SampleFreshness freshness = hal::SampleFreshness::kFresh;  // the worse of the arm and F/T streams
  bool start = false;          // with `request` below, from kIdle/kDone/kFailed
  TouchRequest request;
  bool abort = false;
};

struct TouchOutputs {
  hal::ArmCommand command;
  // Set on the cycle a touch starts, with the probe in free air: zero the wrist sensor
  // then, so its drift since the last touch never reads as contact force.
  bool zero_force_torque = false;
  TouchEvent event = TouchEvent::kTick;
  bool finished = false;       // entered kDone or kFailed this cycle
};

// The table: next state for (state, event). Exposed for exhaustive tests.
TouchState touch_transition(TouchState state, TouchEvent event) noexcept;

// Pure step. RT.
std::pair<TouchMemory, TouchOutputs> touch_step(const TouchMemory& memory, const TouchInputs& inputs) noexcept;

// Thin stateful wrapper for the loop (avoids copying the memory each cycle).
class TouchRoutine {
 public:
  explicit TouchRoutine(const TouchParams& params = {}) noexcept { memory_.params = params; }
  TouchOutputs step(const TouchInputs& inputs) noexcept;  // RT
  const TouchMemory& memory() const noexcept { return memory_; }
  TouchState state() const noexcept { return memory_.state; }
  const TouchResult& result() const noexcept { return memory_.result; }
  void set_params(const TouchParams& params) noexcept { memory_.params = params; }

 private:
  TouchMemory memory_;
};

}  // namespace platehand::fsm
