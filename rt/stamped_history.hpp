#pragma once
// The last Capacity stamped samples of one RT-side stream, readable from the non-RT side
// at any moment by stamp: "where was R1 when this frame was exposed?". One writer (RT),
// any number of readers; both ends are wait-free. The writer never waits for a reader:
// each slot is a seqlock (Boehm, "Can seqlocks get along with programming language
// memory models?", 2012, the variant with release/acquire payload words and no fences)
// whose payload is atomic words, so a reader racing an overwrite sees a changed sequence
// and treats that slot as gone, and no access is a data race in the C++ model
// (ThreadSanitizer agrees).
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

#include "rt/spsc_ring.hpp"

namespace platehand::rt {

template <typename T>
struct StampedSample {
  std::int64_t stamp_ns = 0;
  T value{};
};

template <typename T, std::size_t Capacity>
class StampedHistory {
  static_assert(std::is_trivially_copyable_v<T>, "T must be trivially copyable (it is stored as words)");
  static_assert(Capacity >= 4 && (Capacity & (Capacity - 1)) == 0, "Capacity must be a power of two");
  static constexpr std::size_t kWords = (sizeof(T) + 7) / 8;

 public:
  // RT. Stamps must not decrease; a sample older than the newest is dropped and counted.
  void push_from_rt(std::int64_t stamp_ns, const T& value) noexcept {
    if (pushed_ > 0 && stamp_ns < newest_stamp_ns_) {
      ++out_of_order_;
      return;
    }
    Slot& s = slots_[pushed_ & (Capacity - 1)];
    const std::uint64_t seq = s.sequence.load(std::memory_order_relaxed);
    s.sequence.store(seq + 1, std::memory_order_relaxed);  // odd: being written
    std::array<std::uint64_t, kWords> words{};
    std::memcpy(words.data(), &value, sizeof(T));
    // Release stores: none can become visible before the odd sequence above. (No
    // atomic_thread_fence: GCC's ThreadSanitizer does not support fences.)
    s.stamp_ns.store(stamp_ns, std::memory_order_release);
    for (std::size_t i = 0; i < kWords; ++i) s.words[i].store(words[i], std::memory_order_release);
    s.sequence.store(seq + 2, std::memory_order_release);
    newest_stamp_ns_ = stamp_ns;
    ++pushed_;
    published_.store(pushed_, std::memory_order_release);
  }

  enum class Lookup : std::uint8_t {
    kFound,     // `before.stamp_ns <= stamp_ns <= after.stamp_ns`
    kEmpty,     // nothing pushed yet
    kTooOld,    // older than everything still held
    kTooNew,    // newer than the newest sample (`before` = `after` = the newest)
  };

  // Non-RT. The two samples around `stamp_ns`, searched from the newest back.
  Lookup find_from_non_rt(std::int64_t stamp_ns, StampedSample<T>& before, StampedSample<T>& after) const noexcept {
    const std::uint64_t n = published_.load(std::memory_order_acquire);
    if (n == 0) return Lookup::kEmpty;
    StampedSample<T> newer;
    if (!read_slot(n - 1, newer)) return Lookup::kEmpty;  // cannot happen: the writer moved on a whole ring
    if (stamp_ns >= newer.stamp_ns) {
      before = after = newer;
      return stamp_ns == newer.stamp_ns ? Lookup::kFound : Lookup::kTooNew;
    }
    const std::uint64_t oldest = n > Capacity ? n - Capacity : 0;
    for (std::uint64_t i = n - 1; i-- > oldest;) {
      StampedSample<T> older;
      if (!read_slot(i, older)) return Lookup::kTooOld;  // overwritten while we looked
      if (older.stamp_ns <= stamp_ns) {
        before = older;
        after = newer;
        return Lookup::kFound;
      }
      newer = older;
    }
    return Lookup::kTooOld;
  }

  std::uint64_t pushed() const noexcept { return published_.load(std::memory_order_acquire); }
  std::uint64_t out_of_order() const noexcept { return out_of_order_; }  // RT-owned; read after the RT thread stopped

 private:
  struct alignas(kCacheLine) Slot {
    std::atomic<std::uint64_t> sequence{0};
    std::atomic<std::int64_t> stamp_ns{0};
    std::array<std::atomic<std::uint64_t>, kWords> words{};
  };

  // The sample pushed as number `index`, if it is still that one.
  bool read_slot(std::uint64_t index, StampedSample<T>& out) const noexcept {
    const Slot& s = slots_[index & (Capacity - 1)];
    const std::uint64_t expected = 2 * (index / Capacity + 1);  // each lap adds 2 to a slot's sequence
    const std::uint64_t seq_before = s.sequence.load(std::memory_order_acquire);
    if (seq_before != expected) return false;
    std::array<std::uint64_t, kWords> words{};
    // Acquire loads: the sequence is read again after them, and a word a newer lap wrote
    // brings that lap's odd sequence with it, so a torn read never passes the check.
    const std::int64_t stamp = s.stamp_ns.load(std::memory_order_acquire);
    for (std::size_t i = 0; i < kWords; ++i) words[i] = s.words[i].load(std::memory_order_acquire);
    if (s.sequence.load(std::memory_order_relaxed) != seq_before) return false;
    out.stamp_ns = stamp;
    std::memcpy(&out.value, words.data(), sizeof(T));
    return true;
  }

  std::array<Slot, Capacity> slots_{};
  std::atomic<std::uint64_t> published_{0};
  std::uint64_t pushed_ = 0;            // writer-owned
  std::int64_t newest_stamp_ns_ = 0;    // writer-owned
  std::uint64_t out_of_order_ = 0;      // writer-owned
};

}  // namespace platehand::rt
