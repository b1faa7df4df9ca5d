#pragma once
// Latest-value mailbox between one writer and one reader (triple buffer). Both sides
// are wait-free; the reader always gets the newest complete value, never a torn one.
#include <array>
#include <atomic>
#include <cstdint>

namespace platehand::rt {

template <typename T>
class LatestMailbox {
 public:
  // Writer side.
  void publish(const T& value) noexcept {
    buffers_[write_index_] = value;
    const std::uint8_t previous =
        middle_.exchange(static_cast<std::uint8_t>(write_index_ | kFreshBit), std::memory_order_acq_rel);
    write_index_ = previous & kIndexMask;
  }
  // Reader side. True and fills `out` if a value newer than the last read exists.
  bool read_latest(T& out) noexcept {
    if ((middle_.load(std::memory_order_acquire) & kFreshBit) == 0) return false;
    const std::uint8_t previous = middle_.exchange(read_index_, std::memory_order_acq_rel);
    read_index_ = previous & kIndexMask;
    out = buffers_[read_index_];
    return true;
  }

 private:
  static constexpr std::uint8_t kFreshBit = 0x4;
  static constexpr std::uint8_t kIndexMask = 0x3;
  std::array<T, 3> buffers_{};
  std::uint8_t write_index_ = 0;              // writer-owned
  std::atomic<std::uint8_t> middle_{1};       // shared: index + fresh bit
  std::uint8_t read_index_ = 2;               // reader-owned
};

}  // namespace platehand::rt
