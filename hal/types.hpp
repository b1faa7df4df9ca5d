#pragma once
// Plain data shared by every HAL interface. Fixed-size only: nothing here allocates.
#include <cstdint>

#include <Eigen/Geometry>

namespace platehand::hal {

using Vector6d = Eigen::Matrix<double, 6, 1>;

// Result of a read()/write() call, as in ros2_control's hardware_interface::return_type,
// plus DEACTIVATE so a component can ask the loop to take it down cleanly.
enum class [[nodiscard]] ReturnType : std::uint8_t { kOk, kError, kDeactivate };

// Every sample on every stream carries these two, so that a driver on a real bus
// (CAN, UDP) fits the same interface and a stale or missing sample is visible.
struct StreamHeader {
  std::int64_t stamp_ns = 0;    // acquisition time on the loop's clock
  std::uint64_t sequence = 0;   // strictly increasing per stream; 0 = never received
};

// The loop's time of this cycle (its wake-up) and its period, passed to every read() and
// write(): a driver times its commands, its rate checks and its bus traffic by the
// loop's clock, never by reading one of its own.
struct CycleInfo {
  std::int64_t now_ns = 0;
  std::int64_t period_ns = 0;
};

const char* to_string(ReturnType value) noexcept;

// The worse of two results, as a cycle combines its stages: kOk < kError < kDeactivate.
constexpr ReturnType worst(ReturnType a, ReturnType b) noexcept {
  return static_cast<int>(a) > static_cast<int>(b) ? a : b;
}

}  // namespace platehand::hal
