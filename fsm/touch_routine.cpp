#include "fsm/touch_routine.hpp"

#include <cmath>

namespace platehand::fsm {

const char* to_string(TouchState s) noexcept {
  switch (s) {
    case TouchState::kIdle: return "idle";
    case TouchState::kMoveToStandoff: return "move_to_standoff";
    case TouchState::kSettle: return "settle";
    case TouchState::kApproach: return "approach";
    case TouchState::kRetract: return "retract";
    case TouchState::kDone: return "done";
    case TouchState::kFailed: return "failed";
  }
  return "?";
}
const char* to_string(TouchEvent e) noexcept {
  switch (e) {
    case TouchEvent::kTick: return "tick";
    case TouchEvent::kStart: return "start";
    case TouchEvent::kAbort: return "abort";
    case TouchEvent::kStaleStream: return "stale_stream";
    case TouchEvent::kMotionDone: return "motion_done";
    case TouchEvent::kContact: return "contact";
    case TouchEvent::kMiss: return "miss";
    case TouchEvent::kForceLimit: return "force_limit";
    case TouchEvent::kTimeout: return "timeout";
  }
  return "?";
}
const char* to_string(TouchFailure f) noexcept {
  switch (f) {
    case TouchFailure::kNone: return "none";
    case TouchFailure::kMiss: return "miss";
    case TouchFailure::kTimeout: return "timeout";
    case TouchFailure::kForceLimit: return "force_limit";
    case TouchFailure::kStaleStream: return "stale_stream";
    case TouchFailure::kAborted: return "aborted";
    case TouchFailure::kBadRequest: return "bad_request";
  }
  return "?";
}

namespace {
using S = TouchState;
using E = TouchEvent;
constexpr std::size_t idx(S s) { return static_cast<std::size_t>(s); }
constexpr std::size_t idx(E e) { return static_cast<std::size_t>(e); }

// Rows: state; columns: tick start abort stale motion_done contact miss force_limit timeout.
// A contact ends the approach: the retract that follows is part of the touch.
// A failure during retract still fails the touch (the contact point is kept in the result).
constexpr std::array<std::array<S, kTouchEventCount>, kTouchStateCount> kTable = {{
    /* idle     */ {S::kIdle, S::kMoveToStandoff, S::kIdle, S::kIdle, S::kIdle, S::kIdle, S::kIdle, S::kIdle, S::kIdle},
    /* standoff */ {S::kMoveToStandoff, S::kMoveToStandoff, S::kFailed, S::kFailed, S::kSettle, S::kMoveToStandoff,
                    S::kMoveToStandoff, S::kFailed, S::kFailed},
    /* settle   */ {S::kSettle, S::kSettle, S::kFailed, S::kFailed, S::kApproach, S::kSettle, S::kSettle, S::kFailed,
                    S::kFailed},
    /* approach */ {S::kApproach, S::kApproach, S::kFailed, S::kFailed, S::kApproach, S::kRetract, S::kFailed,
                    S::kFailed, S::kFailed},
    /* retract  */ {S::kRetract, S::kRetract, S::kFailed, S::kFailed, S::kDone, S::kRetract, S::kRetract, S::kFailed,
                    S::kFailed},
    /* done     */ {S::kDone, S::kMoveToStandoff, S::kDone, S::kDone, S::kDone, S::kDone, S::kDone, S::kDone, S::kDone},
    /* failed   */ {S::kFailed, S::kMoveToStandoff, S::kFailed, S::kFailed, S::kFailed, S::kFailed, S::kFailed,
                    S::kFailed, S::kFailed},
}};

double seconds_since(std::int64_t now, std::int64_t then) noexcept { return static_cast<double>(now - then) * 1e-9; }

bool request_is_valid(const TouchRequest& r) noexcept {
  return r.T_base_standoff.matrix().allFinite() && r.approach_direction_base.allFinite() &&
         r.approach_direction_base.norm() > 0.5 && std::isfinite(r.approach_speed_mps) && r.approach_speed_mps > 0.0 &&
         std::isfinite(r.max_travel_m) && r.max_travel_m > 0.0 && std::isfinite(r.retract_distance_m) &&
         r.retract_distance_m >= 0.0;
}

hal::ArmCommand position_command(const Eigen::Isometry3d& target, const geometry::MotionLimits& limits) noexcept {
  hal::ArmCommand c;
  c.mode = hal::ArmMode::kPosition;
  // The trajectory already respects the limits; the arm-side cap is a little above them.
  c.position.T_base_tcp = target;
  c.position.max_linear_speed_mps = limits.max_speed_mps * 1.5;
  c.position.max_angular_speed_radps = limits.max_angular_speed_radps * 1.5;
  return c;
}

hal::ArmCommand impedance_command(const Eigen::Isometry3d& target, const TouchParams& p) noexcept {
  hal::ArmCommand c;
  c.mode = hal::ArmMode::kImpedance;
  c.impedance.T_base_tcp = target;
  c.impedance.stiffness << p.stiffness_npm, p.stiffness_npm, p.stiffness_npm, 50.0, 50.0, 50.0;
  c.impedance.damping << p.damping_nspm, p.damping_nspm, p.damping_nspm, 2.0, 2.0, 2.0;
  c.impedance.force_limit_n = p.force_limit_n;
  return c;
}

void begin_phase(TouchMemory& m, std::int64_t now, double expected_s) noexcept {
  m.phase_start_ns = now;
  m.phase_timeout_s = expected_s + m.params.phase_timeout_margin_s;
}

bool arrived(const TouchMemory& m, const TouchInputs& in, double elapsed) noexcept {
  return m.segment.evaluate(elapsed).finished &&
         (in.arm.T_base_tcp.translation() - m.segment.goal().translation()).norm() <= m.params.arrive_tolerance_m;
}

// Classify the inputs into one event for the current state.
TouchEvent classify(TouchMemory& m, const TouchInputs& in) noexcept {
  if (in.abort) return E::kAbort;
  if (in.start && (m.state == S::kIdle || m.state == S::kDone || m.state == S::kFailed)) return E::kStart;
  if (m.state == S::kIdle || m.state == S::kDone || m.state == S::kFailed) return E::kTick;
  if (in.freshness == hal::SampleFreshness::kStale || in.freshness == hal::SampleFreshness::kNeverReceived)
    return E::kStaleStream;
  const double force_n = in.wrench_base.head<3>().norm();
  m.result.peak_force_n = std::max(m.result.peak_force_n, force_n);
  const double elapsed = seconds_since(in.now_ns, m.phase_start_ns);
  switch (m.state) {
    case S::kMoveToStandoff:
      if (force_n > m.params.abort_force_n) return E::kForceLimit;  // unexpected collision
      if (arrived(m, in, elapsed)) return E::kMotionDone;
      break;
    case S::kSettle:
      if (force_n > m.params.abort_force_n) return E::kForceLimit;
      if (elapsed >= m.params.settle_time_s) return E::kMotionDone;
      break;
    case S::kApproach: {
      if (in.freshness != hal::SampleFreshness::kFresh) break;  // only fresh samples feed the detector
      const DetectorEvent d = m.detector.update(in.arm, in.wrench_base);
      if (d == DetectorEvent::kContact) return E::kContact;
      if (d == DetectorEvent::kMiss) return E::kMiss;
      if (force_n > m.params.abort_force_n) return E::kForceLimit;
      break;
    }
    case S::kRetract:
      if (arrived(m, in, elapsed)) return E::kMotionDone;
      break;
    default: break;
  }
  if (elapsed > m.phase_timeout_s) return E::kTimeout;
  return E::kTick;
}

void fail(TouchMemory& m, TouchEvent e) noexcept {
  switch (e) {
    case E::kAbort: m.result.failure = TouchFailure::kAborted; break;
    case E::kStaleStream: m.result.failure = TouchFailure::kStaleStream; break;
    case E::kMiss: m.result.failure = TouchFailure::kMiss; break;
    case E::kForceLimit: m.result.failure = TouchFailure::kForceLimit; break;
    case E::kTimeout: m.result.failure = TouchFailure::kTimeout; break;
    default: m.result.failure = TouchFailure::kBadRequest; break;
  }
}
}  // namespace

TouchState touch_transition(TouchState state, TouchEvent event) noexcept { return kTable[idx(state)][idx(event)]; }

std::pair<TouchMemory, TouchOutputs> touch_step(const TouchMemory& memory, const TouchInputs& in) noexcept {
  TouchMemory m = memory;
  TouchOutputs out;
  const TouchEvent event = classify(m, in);
  out.event = event;
  const TouchState from = m.state;
  TouchState to = touch_transition(from, event);
  const Eigen::Isometry3d measured = in.arm.T_base_tcp;

  if (to != from || event == E::kStart) {
    switch (to) {
      case S::kMoveToStandoff:
        m.request = in.request;
        m.result = TouchResult();
        m.result.approach_direction_base = in.request.approach_direction_base.normalized();
        if (!request_is_valid(in.request) ||
            !m.segment.plan(measured, in.request.T_base_standoff, m.params.transfer_limits)) {
          m.result.failure = TouchFailure::kBadRequest;
          to = S::kFailed;
          break;
        }
        begin_phase(m, in.now_ns, m.segment.duration());
        out.zero_force_torque = true;
        break;
      case S::kSettle:
        m.hold_pose = m.request.T_base_standoff;
        begin_phase(m, in.now_ns, m.params.settle_time_s);
        break;
      case S::kApproach: {
        const Eigen::Vector3d dir = m.request.approach_direction_base.normalized();
        Eigen::Isometry3d end = m.request.T_base_standoff;
        // The impedance target runs a little past max travel so the arm keeps moving until the miss is declared.
        end.translation() += dir * (m.request.max_travel_m + 0.005);
        geometry::MotionLimits approach = m.params.transfer_limits;
        approach.max_speed_mps = m.request.approach_speed_mps;
        m.segment.plan(m.request.T_base_standoff, end, approach);
        ContactDetectorParams dp = m.params.detector;
        dp.approach_speed_mps = m.request.approach_speed_mps;
        dp.max_travel_m = m.request.max_travel_m;
        m.detector.start(measured.translation(), dir, dp);
        begin_phase(m, in.now_ns, m.segment.duration());
        break;
      }
      case S::kRetract: {
        m.result.has_contact = true;
        m.result.contact_point_base = m.detector.contact_point();
        m.result.contact_stamp_ns = m.detector.contact_stamp_ns();
        m.result.detected_ns = in.now_ns;
        m.result.via = m.detector.via();
        Eigen::Isometry3d back = m.request.T_base_standoff;
        back.translation() = m.result.contact_point_base - m.result.approach_direction_base * m.request.retract_distance_m;
        // Start from the measured pose so the position switch does not jump.
        Eigen::Isometry3d from_pose = measured;
        from_pose.linear() = m.request.T_base_standoff.linear();
        m.segment.plan(from_pose, back, m.params.transfer_limits);
        begin_phase(m, in.now_ns, m.segment.duration());
        break;
      }
      case S::kFailed:
        fail(m, event);
        m.hold_pose = measured;
        break;
      case S::kDone:
        m.hold_pose = m.segment.goal();
        break;
      case S::kIdle: break;
    }
  }
  m.state = to;
  out.finished = (to == S::kDone || to == S::kFailed) && to != from;

  // Output for the state we are now in.
  const double elapsed = seconds_since(in.now_ns, m.phase_start_ns);
  switch (m.state) {
    case S::kMoveToStandoff:
    case S::kRetract:
      out.command = position_command(m.segment.evaluate(elapsed).T_base_tcp, m.params.transfer_limits);
      break;
    case S::kSettle:
      out.command = impedance_command(m.hold_pose, m.params);
      break;
    case S::kApproach:
      out.command = impedance_command(m.segment.evaluate(elapsed).T_base_tcp, m.params);
      break;
    case S::kIdle:
      out.command.mode = hal::ArmMode::kIdle;
      break;
    case S::kDone:
    case S::kFailed:
      // Hold where we are in position mode; a failed approach stops pushing at once.
      out.command = position_command(m.hold_pose, m.params.transfer_limits);
      break;
  }
  return {m, out};
}

TouchOutputs TouchRoutine::step(const TouchInputs& inputs) noexcept {
  auto [next, out] = touch_step(memory_, inputs);
  memory_ = next;
  return out;
}

}  // namespace platehand::fsm
