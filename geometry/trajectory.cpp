#include "geometry/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace platehand::geometry {

bool SpeedProfile::plan(double distance, double max_speed, double max_accel, double max_jerk) noexcept {
  *this = SpeedProfile();
  if (!std::isfinite(distance) || !std::isfinite(max_speed) || !std::isfinite(max_accel) ||
      !std::isfinite(max_jerk) || distance < 0.0 || max_speed <= 0.0 || max_accel <= 0.0)
    return false;
  distance_ = distance;
  if (distance == 0.0) return true;
  trapezoidal_ = max_jerk <= 0.0;
  const double a = max_accel;
  const double j = trapezoidal_ ? std::numeric_limits<double>::infinity() : max_jerk;
  const double a2_over_j = trapezoidal_ ? 0.0 : a * a / j;
  // Accel-phase duration for a given reached speed v.
  auto accel_time = [&](double v) {
    if (v >= a2_over_j) return v / a + (trapezoidal_ ? 0.0 : a / j);
    return 2.0 * std::sqrt(v / j);
  };
  double v = max_speed;
  if (v * accel_time(v) > distance) {  // no cruise: find the speed that just fits
    v = 0.5 * (-a2_over_j + std::sqrt(a2_over_j * a2_over_j + 4.0 * distance * a));
    if (!trapezoidal_ && v < a2_over_j) v = std::cbrt(distance * distance * j / 4.0);
  }
  speed_ = v;
  ta_ = accel_time(v);
  if (trapezoidal_) {
    tj_ = 0.0;
    accel_ = a;
    jerk_ = 0.0;
  } else if (v >= a2_over_j) {
    tj_ = a / j;
    accel_ = a;
    jerk_ = j;
  } else {
    tj_ = 0.5 * ta_;
    jerk_ = j;
    accel_ = j * tj_;
  }
  tv_ = std::max(0.0, (distance - v * ta_) / v);
  duration_ = 2.0 * ta_ + tv_;
  return true;
}

void SpeedProfile::evaluate_accel_half(double t, double& s, double& ds, double& dds) const noexcept {
  const double ap = accel_;
  if (t < tj_) {
    dds = jerk_ * t;
    ds = 0.5 * jerk_ * t * t;
    s = jerk_ * t * t * t / 6.0;
    return;
  }
  const double v1 = 0.5 * jerk_ * tj_ * tj_;
  const double s1 = jerk_ * tj_ * tj_ * tj_ / 6.0;
  const double t_const = ta_ - 2.0 * tj_;
  if (t < tj_ + t_const) {
    const double tau = t - tj_;
    dds = ap;
    ds = v1 + ap * tau;
    s = s1 + v1 * tau + 0.5 * ap * tau * tau;
    return;
  }
  const double v2 = v1 + ap * t_const;
  const double s2 = s1 + v1 * t_const + 0.5 * ap * t_const * t_const;
  const double tau = std::min(t, ta_) - (tj_ + t_const);
  dds = ap - jerk_ * tau;
  ds = v2 + ap * tau - 0.5 * jerk_ * tau * tau;
  s = s2 + v2 * tau + 0.5 * ap * tau * tau - jerk_ * tau * tau * tau / 6.0;
}

void SpeedProfile::evaluate(double t_in, double& s, double& ds, double& dds) const noexcept {
  if (duration_ <= 0.0) {
    s = distance_;
    ds = dds = 0.0;
    return;
  }
  const double k = time_scale_;
  const double base_duration = duration_ / k;
  const double t = std::clamp(t_in / k, 0.0, base_duration);
  if (t <= ta_) {
    evaluate_accel_half(t, s, ds, dds);
  } else if (t <= ta_ + tv_) {
    double s_a, ds_a, dds_a;
    evaluate_accel_half(ta_, s_a, ds_a, dds_a);
    s = s_a + speed_ * (t - ta_);
    ds = speed_;
    dds = 0.0;
  } else {
    evaluate_accel_half(base_duration - t, s, ds, dds);
    s = distance_ - s;
    dds = -dds;
  }
  if (t >= base_duration) {
    s = distance_;
    ds = dds = 0.0;
  }
  ds /= k;
  dds /= k * k;
}

void SpeedProfile::stretch_to(double duration) noexcept {
  if (duration_ > 0.0 && duration > duration_) {
    time_scale_ *= duration / duration_;
    duration_ = duration;
  }
}

bool CartesianSegment::plan(const Pose& start, const Pose& goal, const MotionLimits& limits) noexcept {
  if (!start.matrix().allFinite() || !goal.matrix().allFinite()) return false;
  start_ = start;
  goal_ = goal;
  q_start_ = Eigen::Quaterniond(start.linear()).normalized();
  q_goal_ = Eigen::Quaterniond(goal.linear()).normalized();
  if (q_start_.dot(q_goal_) < 0.0) q_goal_.coeffs() *= -1.0;  // shortest arc
  const Eigen::Vector3d delta = goal.translation() - start.translation();
  length_m_ = delta.norm();
  direction_ = length_m_ > 0.0 ? Eigen::Vector3d(delta / length_m_) : Eigen::Vector3d::Zero();
  angle_rad_ = q_start_.angularDistance(q_goal_);
  // Plan the linear and angular profiles separately, then follow the slower one.
  SpeedProfile linear, angular;
  if (!linear.plan(length_m_, limits.max_speed_mps, limits.max_accel_mps2, limits.max_jerk_mps3)) return false;
  const double angular_jerk = limits.max_jerk_mps3 > 0.0
                                  ? limits.max_jerk_mps3 * limits.max_angular_accel_radps2 / limits.max_accel_mps2
                                  : 0.0;
  if (!angular.plan(angle_rad_, limits.max_angular_speed_radps, limits.max_angular_accel_radps2, angular_jerk))
    return false;
  // Normalise to progress u in [0, 1] along the slower of the two.
  const SpeedProfile& slower = linear.duration() >= angular.duration() ? linear : angular;
  const double scale = slower.distance() > 0.0 ? slower.distance() : 1.0;
  profile_ = slower;
  if (slower.duration() > 0.0) {
    // Re-plan the same shape over u = s / distance.
    const double vmax = (&slower == &linear ? limits.max_speed_mps : limits.max_angular_speed_radps) / scale;
    const double amax = (&slower == &linear ? limits.max_accel_mps2 : limits.max_angular_accel_radps2) / scale;
    const double jmax = (&slower == &linear ? limits.max_jerk_mps3 : angular_jerk) / scale;
    profile_.plan(1.0, vmax, amax, jmax);
  } else {
    profile_.plan(0.0, 1.0, 1.0, 1.0);
  }
  return true;
}

CartesianSample CartesianSegment::evaluate(double t) const noexcept {
  CartesianSample out;
  double u = 1.0, du = 0.0, ddu = 0.0;
  if (profile_.duration() > 0.0) profile_.evaluate(t, u, du, ddu);
  out.finished = t >= profile_.duration();
  out.T_base_tcp = Pose::Identity();
  out.T_base_tcp.translation() = start_.translation() + direction_ * (length_m_ * u);
  out.T_base_tcp.linear() = q_start_.slerp(u, q_goal_).toRotationMatrix();
  out.twist.head<3>() = direction_ * (length_m_ * du);
  if (angle_rad_ > 0.0) {
    const Eigen::AngleAxisd aa(q_goal_ * q_start_.conjugate());
    out.twist.tail<3>() = aa.axis() * (angle_rad_ * du);
  } else {
    out.twist.tail<3>().setZero();
  }
  if (out.finished) out.T_base_tcp = goal_;
  return out;
}

}  // namespace platehand::geometry
