#pragma once
// OnRobot RG2 and 2FG7 grippers over Modbus TCP, through the OnRobot Compute Box: the
// register maps. Sources: the register tables published in open drivers (the ROS 2
// onrobot_driver and the Python "RG" class used with UR robots) for the RG2, and the
// 2FG7 table of the issue that brought this driver, which follows OnRobot's "Connectivity
// Guide" (Modbus TCP, holding registers; confirm against the guide for your firmware).
//
//   transport    Modbus TCP to the Compute Box, port 502; each tool answers under its
//                own unit id (65 for the first tool).
//   functions    FC 3 (read holding registers), FC 16 (write multiple registers).
//   units        widths in 0.1 mm; RG2 force in 0.1 N, 2FG7 force in N, speed in %.
#include <cstdint>

namespace platehand::drivers::onrobot {

inline constexpr int kDefaultPort = 502;
inline constexpr int kDefaultUnitId = 65;

namespace rg2 {
inline constexpr std::uint16_t kTargetForce = 0;        // 0.1 N (RG2: 0..400 = 0..40 N)
inline constexpr std::uint16_t kTargetWidth = 1;        // 0.1 mm (RG2: 0..1100 = 0..110 mm)
inline constexpr std::uint16_t kControl = 2;            // writing it starts the motion
inline constexpr std::uint16_t kControlGrip = 1;
inline constexpr std::uint16_t kControlStop = 8;
inline constexpr std::uint16_t kControlGripWithOffset = 16;
inline constexpr std::uint16_t kWidth = 267;            // 0.1 mm, without fingertip offset
inline constexpr std::uint16_t kStatus = 268;
inline constexpr std::uint16_t kStatusBusy = 1u << 0;
inline constexpr std::uint16_t kStatusGripDetected = 1u << 1;
inline constexpr std::uint16_t kStatusSafetyMask = 0x7Cu;  // bits 2..6: safety switches and errors
inline constexpr std::uint16_t kWidthWithOffset = 275;  // 0.1 mm
// One read covers 267..275.
inline constexpr std::uint16_t kStatusBlockStart = kWidth;
inline constexpr int kStatusBlockCount = kWidthWithOffset - kWidth + 1;
inline constexpr double kMaxWidthM = 0.110;
inline constexpr double kMinForceN = 3.0;
inline constexpr double kMaxForceN = 40.0;
}  // namespace rg2

namespace fg7 {  // 2FG7
inline constexpr std::uint16_t kTargetWidth = 0x0000;   // 0.1 mm
inline constexpr std::uint16_t kTargetForce = 0x0001;   // N (20..140)
inline constexpr std::uint16_t kTargetSpeed = 0x0002;   // % (10..100)
inline constexpr std::uint16_t kCommand = 0x0003;       // writing it starts the motion
inline constexpr std::uint16_t kCommandGripExternal = 1;
inline constexpr std::uint16_t kCommandGripInternal = 2;
inline constexpr std::uint16_t kCommandStop = 3;
inline constexpr std::uint16_t kStatus = 0x0100;
inline constexpr std::uint16_t kStatusBusy = 1u << 0;
inline constexpr std::uint16_t kStatusGripDetected = 1u << 1;
inline constexpr std::uint16_t kExternalWidth = 0x0101;  // 0.1 mm
inline constexpr std::uint16_t kInternalWidth = 0x0102;
inline constexpr std::uint16_t kMinExternalWidth = 0x0103;
inline constexpr std::uint16_t kMaxExternalWidth = 0x0104;
inline constexpr std::uint16_t kMinInternalWidth = 0x0105;
inline constexpr std::uint16_t kMaxInternalWidth = 0x0106;
inline constexpr std::uint16_t kForce = 0x0107;          // N
inline constexpr std::uint16_t kStatusBlockStart = kStatus;
inline constexpr int kStatusBlockCount = kForce - kStatus + 1;
inline constexpr double kMinForceN = 20.0;
inline constexpr double kMaxForceN = 140.0;
}  // namespace fg7

}  // namespace platehand::drivers::onrobot
