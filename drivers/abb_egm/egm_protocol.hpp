#pragma once
// ABB Externally Guided Motion (EGM), pose guidance over UDP: the protocol map.
// Sources: ABB Application manual "Externally Guided Motion" (3HAC073318-001,
// RobotWare 7); the message set is egm.proto beside this file, written from the field
// numbers published with abb_robot_client and abb_libegm.
//
//   who starts   The robot controller. RAPID's EGMSetupUC names a UDP "transmission
//                protocol" device (PC address and port); EGMActPose + EGMRunPose start
//                the session, and the controller then sends EgmRobot to that port.
//   rate         One EgmRobot per EGM cycle: every 4 ms at the fastest (250 Hz), set by
//                the UC device's sample rate.
//   answer       The PC (the "sensor") answers each EgmRobot with one EgmSensor, to the
//                address and port the EgmRobot came from. A controller that hears no
//                answer for the RAPID CommTimeout stops the motion with an error.
//   units        Positions in mm, orientation as a unit quaternion u0 (w), u1..u3 (x, y, z),
//                joints in degrees, speedRef in mm/s and deg/s, times in ms (header.tm)
//                or seconds + microseconds (EgmClock).
//   frames       Pose mode: the TCP of the tool and work object RAPID named in EGMActPose,
//                here set up so that feedback and planned are T_base_tcp of the arm.
#include <cstddef>
#include <cstdint>

namespace platehand::drivers::abb_egm {

inline constexpr std::uint16_t kDefaultPortRob1 = 6510;  // the usual UC device ports, ROB_1 / ROB_2
inline constexpr std::uint16_t kDefaultPortRob2 = 6511;
inline constexpr double kFastestCycleS = 0.004;          // 250 Hz
// Largest datagram accepted. A full EgmRobot (6 joints, pose, planned, states, force) is
// about 400 bytes; anything near the UDP limit is not EGM.
inline constexpr std::size_t kMaxDatagramBytes = 1400;

// header.mtype (EgmHeader.MessageType).
enum class MessageType : std::uint8_t { kUndefined = 0, kCommand = 1, kData = 2, kCorrection = 3, kPathCorrection = 4 };
// EgmMotorState.state, EgmMCIState.state, EgmRapidCtrlExecState.state.
enum class MotorState : std::uint8_t { kUndefined = 0, kOn = 1, kOff = 2 };
enum class MciState : std::uint8_t { kUndefined = 0, kError = 1, kStopped = 2, kRunning = 3 };
enum class RapidExecState : std::uint8_t { kUndefined = 0, kStopped = 1, kRunning = 2 };

inline constexpr double kMmPerM = 1000.0;

}  // namespace platehand::drivers::abb_egm
