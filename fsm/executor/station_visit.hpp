#pragma once
// What the station executor's parts share, private to fsm/executor: the visit under way
// and the gripper commands. Split by concept: station_executor.cpp (custody, steps and
// runs), executor_motion.cpp (planned and retried arm moves, the base), executor_localize.cpp
// (drive, dock, marker, touch, solve), executor_handover.cpp (insert, place, pick).
#include <array>
#include <optional>
#include <sstream>
#include <string>

#include "fsm/executor/station_executor.hpp"

namespace platehand::fsm::executor::detail {
using geometry::Pose;
inline constexpr double kFrameRateHz = 30.0;
inline constexpr double kOpenWidthM = 0.105;
inline constexpr double kCloseWidthM = 0.075;
inline constexpr double kGripForceN = 20.0;

inline Eigen::Matrix3d down() { return Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX()).toRotationMatrix(); }
inline hal::GripperCommand open_command() {
  hal::GripperCommand c;
  c.width_m = kOpenWidthM;
  return c;
}
inline hal::GripperCommand grip_command() {
  hal::GripperCommand c;
  c.width_m = kCloseWidthM;
  c.force_n = kGripForceN;
  return c;
}
inline std::string fmt(double v, int digits = 1) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}
}  // namespace platehand::fsm::executor::detail

namespace platehand::fsm::executor {

using geometry::Pose;

struct StationExecutor::Visit {
  const config::StationConfig* station = nullptr;
  const config::InstrumentConfig* inst = nullptr;
  StationAction action = StationAction::kPlace;
  std::string plate;                     // the step's plate ("": custody's at the instrument, or R2's)
  std::optional<Pose> T_R1_0_marker;     // vision estimate
  std::optional<Pose> T_R1_0_inst;       // touch estimate
  Pose T_world_handover = Pose::Identity();
  TouchLocalizeOutcome touch;
  bool touched = false;
  std::array<bool, 3> retouch_faces{};
  std::array<int, 3> face_retries{};
  std::string error;
  std::string last_fault;  // the last recoverable failure, for the cause of a safe stop after retries
};

}  // namespace platehand::fsm::executor
