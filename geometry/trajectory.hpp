#pragma once
// Straight-line Cartesian segment with a jerk-limited (7-phase S-curve, symmetric)
// or trapezoidal speed profile along the path; rotation follows by slerp on the same
// normalised progress. Planning is cheap and allocation-free; evaluate() is RT-safe.
#include <cstdint>

#include "geometry/se3.hpp"

namespace platehand::geometry {

struct MotionLimits {
  double max_speed_mps = 0.1;
  double max_accel_mps2 = 0.5;
  double max_jerk_mps3 = 5.0;          // <= 0 selects the trapezoidal profile
  double max_angular_speed_radps = 0.8;
  double max_angular_accel_radps2 = 3.0;
};

// Scalar profile from 0 to `distance`, at rest at both ends.
class SpeedProfile {
 public:
  SpeedProfile() = default;
  // Returns false (and leaves a zero-length profile) for non-finite or non-positive limits.
  bool plan(double distance, double max_speed, double max_accel, double max_jerk) noexcept;
  double duration() const noexcept { return duration_; }
  double distance() const noexcept { return distance_; }
  // Position, speed and acceleration at time t (clamped to [0, duration]).
  void evaluate(double t, double& s, double& ds, double& dds) const noexcept;
  // Time-scaled copy that lasts `duration` (>= own duration) along the same shape.
  void stretch_to(double duration) noexcept;

 private:
  double distance_ = 0.0;
  double duration_ = 0.0;
  double time_scale_ = 1.0;  // evaluate the base profile at t / time_scale_
  // Base profile: phase durations and peak values.
  double tj_ = 0.0, ta_ = 0.0, tv_ = 0.0;  // jerk phase, accel phase (incl. jerk), cruise
  double jerk_ = 0.0, accel_ = 0.0, speed_ = 0.0;
  bool trapezoidal_ = true;
  void evaluate_accel_half(double t, double& s, double& ds, double& dds) const noexcept;
};

struct CartesianSample {
  Pose T_base_tcp = Pose::Identity();
  Vector6d twist = Vector6d::Zero();  // [v; w] in the base frame
  bool finished = false;
};

class CartesianSegment {
 public:
  // Non-RT or RT (no allocation). False on non-finite input or bad limits.
  bool plan(const Pose& start, const Pose& goal, const MotionLimits& limits) noexcept;
  CartesianSample evaluate(double t) const noexcept;  // RT
  double duration() const noexcept { return profile_.duration(); }
  const Pose& start() const noexcept { return start_; }
  const Pose& goal() const noexcept { return goal_; }

 private:
  Pose start_ = Pose::Identity();
  Pose goal_ = Pose::Identity();
  Eigen::Quaterniond q_start_ = Eigen::Quaterniond::Identity();
  Eigen::Quaterniond q_goal_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d direction_ = Eigen::Vector3d::Zero();
  double length_m_ = 0.0;
  double angle_rad_ = 0.0;
  SpeedProfile profile_;  // over normalised progress u in [0, 1]
};

}  // namespace platehand::geometry
