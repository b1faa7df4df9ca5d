#pragma once
// The software receive filter of the buses the kernel does not filter for (udp, log,
// mem). Set before activation (non-RT); passes() is RT-safe. Error frames always pass.
#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

#include "drivers/can/can_frame.hpp"

namespace platehand::drivers::can {

class IdFilter {
 public:
  void assign(std::span<const std::uint32_t> ids) {  // non-RT; empty passes everything
    ids_.assign(ids.begin(), ids.end());
    std::sort(ids_.begin(), ids_.end());
  }
  bool passes(const CanFrame& f) const noexcept {
    return f.error || ids_.empty() || std::binary_search(ids_.begin(), ids_.end(), f.id);
  }

 private:
  std::vector<std::uint32_t> ids_;
};

}  // namespace platehand::drivers::can
