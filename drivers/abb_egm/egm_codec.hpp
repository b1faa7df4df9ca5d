#pragma once
// EgmRobot / EgmSensor to and from plain data, for both ends of the wire: the driver
// (the PC, the "sensor") and the simulated robot controller in drivers/sim. Protobuf
// allocates, so the codec runs on non-RT threads only; each codec object reuses its
// messages. Every decode checks what it takes: a datagram that is not EGM, or carries
// non-finite or out-of-range values, is refused with the reason, never half-applied.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>

#include <Eigen/Geometry>

#include "drivers/abb_egm/egm_protocol.hpp"

namespace platehand::drivers::abb_egm {

inline constexpr std::size_t kMaxJoints = 7;

// One EgmRobot, in SI units (m, rad) and the arm's base frame.
struct RobotFeedback {
  std::uint32_t seqno = 0;
  std::uint32_t tm_ms = 0;
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();  // feedBack.cartesian
  bool has_feedback_time = false;
  double feedback_time_s = 0.0;                                  // feedBack.time
  std::array<double, kMaxJoints> joints_rad{};                   // feedBack.joints
  std::size_t joint_count = 0;
  bool has_planned = false;
  Eigen::Isometry3d T_base_planned = Eigen::Isometry3d::Identity();  // planned.cartesian
  MotorState motors = MotorState::kUndefined;
  MciState mci = MciState::kUndefined;
  bool mci_convergence_met = false;
  RapidExecState rapid = RapidExecState::kUndefined;
  bool has_measured_force = false;
  bool force_control_active = false;                 // measuredForce.fcActive
  std::array<double, 6> measured_force{};            // measuredForce.force, as sent (N, N m)
  std::size_t measured_force_count = 0;
  double utilization_rate = 0.0;                     // percent of the EGM cycle used
};

// One EgmSensor: the pose the arm should go to, and optionally its speed.
struct SensorTarget {
  std::uint32_t seqno = 0;
  std::uint32_t tm_ms = 0;
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();  // planned.cartesian
  bool has_speed_ref = false;
  Eigen::Matrix<double, 6, 1> speed_ref = Eigen::Matrix<double, 6, 1>::Zero();  // [m/s; rad/s]
};

enum class DecodeError : std::uint8_t {
  kOk,
  kTooLarge,          // over kMaxDatagramBytes
  kNotProtobuf,       // the bytes do not parse as the message
  kNoHeader,          // no header, or no seqno in it
  kWrongMessageType,  // header.mtype is not the one this direction carries
  kNoPose,            // no cartesian pose (position and quaternion or Euler angles)
  kNonFinite,         // a NaN or infinity in a value we use
  kBadQuaternion,     // norm far from 1 (or zero)
  kOutOfRange,        // a position beyond 100 m, a joint beyond 10 turns, a speed beyond 10 m/s
  kTooManyValues,     // more joints or force values than any arm sends
};
inline constexpr std::size_t kDecodeErrorCount = 10;
const char* to_string(DecodeError error) noexcept;

class EgmCodec {
 public:
  EgmCodec();
  ~EgmCodec();
  EgmCodec(const EgmCodec&) = delete;
  EgmCodec& operator=(const EgmCodec&) = delete;

  // The PC's side.
  DecodeError decode_robot(const std::uint8_t* data, std::size_t size, RobotFeedback& out);
  // Bytes written to `out`, 0 when `capacity` is too small.
  std::size_t encode_sensor(const SensorTarget& target, std::uint8_t* out, std::size_t capacity);

  // The robot controller's side (the simulated GoFa).
  DecodeError decode_sensor(const std::uint8_t* data, std::size_t size, SensorTarget& out);
  std::size_t encode_robot(const RobotFeedback& feedback, std::uint8_t* out, std::size_t capacity);

 private:
  struct Messages;
  std::unique_ptr<Messages> messages_;
};

}  // namespace platehand::drivers::abb_egm
