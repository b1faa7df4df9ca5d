#pragma once
// Robotous RFT series (RFT40/60/64/76/80...) over CAN, 1 Mbit/s.
// Sources: the vendor's RFT interface sample and manual as quoted by open drivers
// (e.g. CORC's RobotousRFT, UniMelb, which documents the split of the 16-byte reply
// over the two response ids). Everything model-dependent is a driver param.
//
// Ids (11-bit, configurable on the sensor): one command id, two response ids.
//   defaults here: command 0x64, response 0x01 then 0x02 (assumed factory defaults;
//   set them from the sensor's label or its configuration tool).
//
// Command frame: 8 data bytes, byte 0 the command, the rest its arguments, zero padded.
//   0x01 product name          -> reply bytes 1..15 ASCII
//   0x02 serial number         -> reply bytes 1..15 ASCII
//   0x03 firmware version      -> reply bytes 1..15 ASCII
//   0x08 set filter            byte 1 type (0 off, 1 first-order low-pass), byte 2 cutoff code
//                              -> reply byte 1 result (1 ok), byte 2 error code
//   0x0A one sample            -> data reply (below)
//   0x0B start streaming       -> data replies at the output rate until 0x0C
//   0x0C stop streaming        (no reply)
//   0x0F set output rate       byte 1 rate code -> reply byte 1 result, byte 2 error code
//   0x11 set bias              byte 1: 1 on (the current load becomes zero), 0 off (no reply)
//   0x12 overload count        -> reply bytes 1..6 count per axis Fx..Tz
//
// Reply: 16 bytes in two frames of 8, first on response id 1, then on response id 2.
//   byte 0 echoes the command; data reply bytes 1..12 Fx Fy Fz Tx Ty Tz as big-endian
//   int16; byte 13 overload status (bit i: axis i over range); bytes 14..15 reserved.
//   Scale: N = raw / force_divisor, N m = raw / torque_divisor (50 and 2000 published
//   for the common models; they differ by model, hence params).
#include <array>
#include <cstdint>

namespace platehand::drivers::robotous_rft {

inline constexpr std::uint32_t kDefaultCommandId = 0x64;
inline constexpr std::uint32_t kDefaultResponseId1 = 0x01;
inline constexpr std::uint32_t kDefaultResponseId2 = 0x02;
inline constexpr double kDefaultForceDivisor = 50.0;
inline constexpr double kDefaultTorqueDivisor = 2000.0;

enum class Command : std::uint8_t {
  kProductName = 0x01,
  kSerialNumber = 0x02,
  kFirmwareVersion = 0x03,
  kSetFilter = 0x08,
  kOneSample = 0x0A,
  kStartStreaming = 0x0B,
  kStopStreaming = 0x0C,
  kSetOutputRate = 0x0F,
  kSetBias = 0x11,
  kOverloadCount = 0x12,
};

enum class FilterType : std::uint8_t { kNone = 0, kFirstOrderLowPass = 1 };

// Output rate codes (0 is the power-on default, 200 Hz).
inline constexpr std::array<int, 9> kOutputRateHz = {200, 10, 20, 50, 100, 200, 333, 500, 1000};
// First-order low-pass cutoff codes 1..14 (code 0: filter off).
inline constexpr std::array<int, 15> kFilterCutoffHz = {0, 500, 300, 200, 150, 100, 50, 40, 30, 20, 10, 5, 3, 2, 1};

inline constexpr std::size_t kReplyBytes = 16;
inline constexpr std::size_t kOverloadByte = 13;

}  // namespace platehand::drivers::robotous_rft
