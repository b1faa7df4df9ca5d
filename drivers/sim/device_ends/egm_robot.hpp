#pragma once
// The device side of ABB EGM: a simulated robot controller (a GoFa's OmniCore running
// EGMRunPose) for one arm of the simulated cell. It streams EgmRobot every 4 ms to the
// PC's address, latches each EgmSensor's planned pose (and speedRef) as the target of
// the arm's position servo, and ends
// the session as the real controller does when the PC stops answering (CommTimeout):
// MCI stopped, arm braked. The servo is a stiff spring and damper with the speed
// reference as feed-forward (a cobot's joint servos seen at the TCP): in free space it
// tracks the planned path, against an instrument it presses with servo stiffness times
// the overshoot, which is what the wrist sensor then reads. Protocol: drivers/abb_egm/egm_protocol.hpp.
// Non-RT (protobuf allocates); poll() expects the cell already advanced to now_ns.
#include <atomic>
#include <cstdint>
#include <memory>
#include <random>

#include <netinet/in.h>
#include <string>

#include "drivers/abb_egm/egm_codec.hpp"
#include "drivers/sim/world/sim_cell.hpp"
#include "rt/cycle_stats.hpp"

namespace platehand::drivers::sim {

struct SimEgmRobotParams {
  std::string sensor_address = "127.0.0.1";  // the PC (the UC device's remote address)
  int sensor_port = 6510;
  std::string bind_address = "127.0.0.1";
  int bind_port = 0;                         // the controller's own port; 0: any
  double cycle_s = 0.004;                    // EGM sample rate (4 ms = 250 Hz)
  double comm_timeout_s = 1.0;               // RAPID EGMActPose \CommTimeout
  // A RAPID program that runs EGMRunPose in a loop, as most EGM programs do, starts EGM
  // again this long after a CommTimeout; < 0: it does not (the session stays ended).
  double restart_after_s = -1.0;
  double servo_stiffness_n_per_m = 3000.0;   // TCP stiffness of the position servo (assumed, a cobot's)
  double servo_damping_ratio = 0.7;
  double servo_force_limit_n = 150.0;        // the servo's force saturates here (GoFa's contact force class)
  // EGM feedback is the encoders' forward kinematics: smooth, not white. The arm's
  // repeatability (the cell's noise.position_sigma) is a slowly wandering offset with
  // this correlation time, so that differencing the pose gives a usable velocity.
  double feedback_error_correlation_s = 1.0;
  std::uint64_t seed = 1;
};

struct SimEgmRobotCounters {
  std::uint64_t sent = 0;
  std::uint64_t send_failures = 0;
  std::uint64_t targets = 0;           // accepted EgmSensor messages
  std::uint64_t bad_messages = 0;      // EgmSensor that did not decode
  std::uint64_t comm_timeouts = 0;     // sessions ended for lack of answers
  std::uint64_t dropped = 0;           // EgmRobot not sent by a scripted drop
};

class SimEgmRobot {
 public:
  SimEgmRobot(SimCell& cell, ArmId arm, const SimEgmRobotParams& params);  // opens the socket; throws on failure
  ~SimEgmRobot();
  SimEgmRobot(const SimEgmRobot&) = delete;
  SimEgmRobot& operator=(const SimEgmRobot&) = delete;

  void poll(std::int64_t now_ns);

  // Faults (tests, HIL): send nothing until `until_ns` (the PC sees a stale stream);
  // report motors off (the arm stops and the PC must not expect it to follow).
  void drop_until(std::int64_t until_ns) noexcept { drop_until_ns_.store(until_ns); }  // any thread
  void set_motors_off(bool off) noexcept { motors_off_.store(off); }  // any thread
  // RAPID restarts EGMRunPose after a CommTimeout (an operator's restart).
  void restart_session() noexcept { session_stopped_ = false; }

  bool session_running() const noexcept { return !session_stopped_; }
  bool guided() const noexcept { return have_target_; }  // an EgmSensor arrived in this session
  const SimEgmRobotCounters& counters() const noexcept { return counters_; }
  // EgmRobot sent to EgmSensor received, by the kernel's receive time stamp.
  const rt::LatencyHistogram& round_trip() const noexcept { return round_trip_; }
  int bound_port() const noexcept { return bound_port_; }

 private:
  void receive(std::int64_t now_ns);
  SimCell& cell_;
  ArmId arm_;
  SimEgmRobotParams params_;
  abb_egm::EgmCodec codec_;
  int fd_ = -1;
  sockaddr_in sensor_addr_{};
  int bound_port_ = 0;
  std::int64_t next_send_ns_ = -1;
  std::int64_t last_target_ns_ = 0;
  std::atomic<std::int64_t> drop_until_ns_{0};
  std::int64_t last_send_realtime_ns_ = 0;
  bool awaiting_reply_ = false;
  bool have_target_ = false;
  std::atomic<bool> motors_off_{false};
  bool session_stopped_ = false;
  std::int64_t stopped_at_ns_ = 0;  // when the CommTimeout ended the session
  std::uint32_t seqno_ = 0;
  std::int64_t start_ns_ = 0;
  Eigen::Isometry3d target_ = Eigen::Isometry3d::Identity();
  Eigen::Vector3d feedback_error_m_ = Eigen::Vector3d::Zero();
  std::int64_t last_feedback_ns_ = -1;
  std::mt19937_64 rng_;
  std::mt19937_64 force_rng_;  // measuredForce's noise, apart so the pose noise keeps its stream
  SimEgmRobotCounters counters_;
  rt::LatencyHistogram round_trip_;
};

}  // namespace platehand::drivers::sim
