#pragma once
// CANopen (CiA 301) and the CiA 402 drive profile, as far as a servo-electric gripper
// driven as a profile-position axis needs them. Sources: CiA 301 v4.2 and CiA 402-2
// (object and bit definitions as published, e.g. in CANopenNode's CO_SDOserver.h abort
// codes and ros2_canopen's canopen_402_driver state handling).
//
// COB-IDs (predefined connection set, node id 1..127):
//   0x000        NMT command   [command, node]  (node 0: all)
//   0x080        SYNC          (no data)
//   0x080+node   EMCY          [error code LE16, error register, 5 manufacturer bytes]
//   0x180+node   TPDO1  0x280+node TPDO2   (drive -> controller)
//   0x200+node   RPDO1  0x300+node RPDO2   (controller -> drive)
//   0x580+node   SDO server -> client      0x600+node SDO client -> server
//   0x700+node   heartbeat     [NMT state]
//
// Expedited SDO (8 bytes: command, index LE16, subindex, data LE32):
//   download request 0x23/0x27/0x2B/0x2F (4/3/2/1 bytes) -> response 0x60
//   upload request   0x40 -> response 0x43/0x47/0x4B/0x4F (4/3/2/1 bytes), or 0x42 (size not given)
//   abort            0x80, abort code LE32 in bytes 4..7
//
// CiA 402 objects used: 0x6040 controlword u16, 0x6041 statusword u16, 0x6060 modes of
// operation i8 (1 = profile position), 0x6061 modes display i8, 0x607A target position
// i32, 0x6064 position actual i32, 0x606C velocity actual i32, 0x6077 torque actual i16
// (per mille of rated torque), 0x6072 max torque u16 (per mille), 0x6081 profile
// velocity u32, 0x603F error code u16. CiA 301: 0x1000 device type (low 16 bits 402),
// 0x1017 producer heartbeat time u16 ms, 0x1400/0x1401 RPDO comm, 0x1600/0x1601 RPDO map,
// 0x1800/0x1801 TPDO comm, 0x1A00/0x1A01 TPDO map.
#include <cstdint>

namespace platehand::drivers::canopen {

inline constexpr std::uint32_t kNmtId = 0x000;
inline constexpr std::uint32_t kSyncId = 0x080;
inline constexpr std::uint32_t kEmcyBase = 0x080;
inline constexpr std::uint32_t kTpdo1Base = 0x180;
inline constexpr std::uint32_t kRpdo1Base = 0x200;
inline constexpr std::uint32_t kTpdo2Base = 0x280;
inline constexpr std::uint32_t kRpdo2Base = 0x300;
inline constexpr std::uint32_t kSdoTxBase = 0x580;  // server (drive) -> client
inline constexpr std::uint32_t kSdoRxBase = 0x600;  // client -> server (drive)
inline constexpr std::uint32_t kHeartbeatBase = 0x700;

enum class NmtCommand : std::uint8_t {
  kStart = 0x01, kStop = 0x02, kEnterPreOperational = 0x80, kResetNode = 0x81, kResetCommunication = 0x82
};
enum class NmtState : std::uint8_t { kBootUp = 0x00, kStopped = 0x04, kOperational = 0x05, kPreOperational = 0x7F };

inline constexpr std::uint8_t kSdoDownload4 = 0x23, kSdoDownload3 = 0x27, kSdoDownload2 = 0x2B, kSdoDownload1 = 0x2F;
inline constexpr std::uint8_t kSdoDownloadResponse = 0x60;
inline constexpr std::uint8_t kSdoUploadRequest = 0x40;
inline constexpr std::uint8_t kSdoAbort = 0x80;

// SDO abort codes (CiA 301 table 22).
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kAbortBadCommand = 0x05040001;
inline constexpr std::uint32_t kAbortUnsupportedAccess = 0x06010000;
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001;
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kAbortNotMappable = 0x06040041;
inline constexpr std::uint32_t kAbortPdoTooLong = 0x06040042;
inline constexpr std::uint32_t kAbortLengthMismatch = 0x06070010;
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011;
inline constexpr std::uint32_t kAbortValueRange = 0x06090030;
inline constexpr std::uint32_t kAbortValueTooHigh = 0x06090031;
inline constexpr std::uint32_t kAbortValueTooLow = 0x06090032;
inline constexpr std::uint32_t kAbortGeneral = 0x08000000;
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;

// CiA 402 objects.
inline constexpr std::uint16_t kDeviceType = 0x1000;
inline constexpr std::uint16_t kProducerHeartbeatTime = 0x1017;
inline constexpr std::uint16_t kRpdoCommBase = 0x1400, kRpdoMapBase = 0x1600, kTpdoCommBase = 0x1800, kTpdoMapBase = 0x1A00;
inline constexpr std::uint16_t kErrorCode = 0x603F;
inline constexpr std::uint16_t kControlword = 0x6040;
inline constexpr std::uint16_t kStatusword = 0x6041;
inline constexpr std::uint16_t kModesOfOperation = 0x6060;
inline constexpr std::uint16_t kModesOfOperationDisplay = 0x6061;
inline constexpr std::uint16_t kPositionActual = 0x6064;
inline constexpr std::uint16_t kVelocityActual = 0x606C;
inline constexpr std::uint16_t kMaxTorque = 0x6072;
inline constexpr std::uint16_t kTorqueActual = 0x6077;
inline constexpr std::uint16_t kTargetPosition = 0x607A;
inline constexpr std::uint16_t kProfileVelocity = 0x6081;
inline constexpr std::int8_t kProfilePositionMode = 1;
inline constexpr std::uint16_t kProfile402 = 402;

// Controlword commands (CiA 402 table 30) and bits.
inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;       // rising edge of bit 7
inline constexpr std::uint16_t kCwNewSetPoint = 0x0010;      // pp mode bit 4
inline constexpr std::uint16_t kCwChangeImmediately = 0x0020;  // pp mode bit 5
inline constexpr std::uint16_t kCwHalt = 0x0100;

// Statusword bits.
inline constexpr std::uint16_t kSwVoltageEnabled = 0x0010;
inline constexpr std::uint16_t kSwWarning = 0x0080;
inline constexpr std::uint16_t kSwRemote = 0x0200;
inline constexpr std::uint16_t kSwTargetReached = 0x0400;
inline constexpr std::uint16_t kSwSetPointAcknowledge = 0x1000;  // pp mode bit 12
inline constexpr std::uint16_t kSwFollowingError = 0x2000;

}  // namespace platehand::drivers::canopen
