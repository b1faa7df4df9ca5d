#pragma once
// A device's link as its driver measures it, for devices reached by request (the base,
// the instruments) or by frames on demand (the camera). One rule with every device: a run
// of failed requests, or silence past the driver's stated bound, is a fault. Streams
// (arms, F/T) are judged by their samples' stamps instead (hal/stream_monitor.hpp).
#include <algorithm>
#include <array>
#include <cstdint>
#include <string_view>

namespace platehand::hal {

struct LinkHealth {
  bool ok = true;
  std::uint32_t failed_requests_in_a_row = 0;
  double silent_s = 0.0;                // since the device last answered
  std::array<char, 160> cause{};        // !ok: why (NUL-terminated)
  void set_cause(std::string_view why) noexcept {
    const std::size_t n = std::min(why.size(), cause.size() - 1);
    for (std::size_t i = 0; i < n; ++i) cause[i] = why[i];
    cause[n] = '\0';
  }
  const char* cause_text() const noexcept { return cause.data(); }
};

}  // namespace platehand::hal
