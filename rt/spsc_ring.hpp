#pragma once
// Bounded single-producer/single-consumer ring. Wait-free, allocation-free after
// construction; Capacity must be a power of two. One slot is never wasted: head and
// tail are free-running counters.
#include <array>
#include <atomic>
#include <cstddef>
#include <new>
#include <type_traits>

namespace platehand::rt {

inline constexpr std::size_t kCacheLine = 64;

template <typename T, std::size_t Capacity>
class SpscRing {
  static_assert(Capacity >= 2 && (Capacity & (Capacity - 1)) == 0, "Capacity must be a power of two");
  // Copying must not throw or allocate; Eigen's fixed-size types qualify though their
  // assignment is not declared noexcept, so only copy-assignability is checked here.
  static_assert(std::is_copy_assignable_v<T>, "T must be copy-assignable");

 public:
  // Producer side (RT-safe). False when full: the caller counts the drop.
  bool try_push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ == Capacity) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ == Capacity) return false;
    }
    slots_[head & (Capacity - 1)] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  // Consumer side. False when empty.
  bool try_pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[tail & (Capacity - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  // Approximate from either side.
  std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  static constexpr std::size_t capacity() noexcept { return Capacity; }

 private:
  alignas(kCacheLine) std::atomic<std::size_t> head_{0};
  std::size_t tail_cache_ = 0;  // producer's view of tail
  alignas(kCacheLine) std::atomic<std::size_t> tail_{0};
  std::size_t head_cache_ = 0;  // consumer's view of head
  alignas(kCacheLine) std::array<T, Capacity> slots_{};
};

}  // namespace platehand::rt
