#pragma once
// Tells the loop whether a stream delivered a fresh sample this cycle.
#include <cstdint>

#include "hal/types.hpp"

namespace platehand::hal {

enum class SampleFreshness : std::uint8_t { kFresh, kRepeated, kStale, kNeverReceived, kOutOfOrder };
const char* to_string(SampleFreshness freshness) noexcept;

class StreamMonitor {
 public:
  explicit StreamMonitor(std::int64_t max_age_ns = 3'000'000) noexcept : max_age_ns_(max_age_ns) {}

  // RT. kRepeated: same sequence as last cycle but still young; kStale: older than max age.
  SampleFreshness check(const StreamHeader& header, std::int64_t now_ns) noexcept;

  std::uint64_t stale_count() const noexcept { return stale_count_; }
  std::uint64_t repeated_count() const noexcept { return repeated_count_; }
  std::uint64_t out_of_order_count() const noexcept { return out_of_order_count_; }
  void reset() noexcept { *this = StreamMonitor(max_age_ns_); }

 private:
  std::int64_t max_age_ns_;
  std::uint64_t last_sequence_ = 0;
  std::int64_t last_fresh_stamp_ns_ = 0;
  std::uint64_t stale_count_ = 0;
  std::uint64_t repeated_count_ = 0;
  std::uint64_t out_of_order_count_ = 0;
};

}  // namespace platehand::hal
