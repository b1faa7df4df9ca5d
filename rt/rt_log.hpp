#pragma once
// RT log: the RT thread records fixed-size entries (a static message plus up to four
// numbers) into a lock-free ring; a non-RT drain thread formats and prints them.
// Recording never allocates, locks, formats or does I/O. A full ring drops and counts.
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <thread>

#include "rt/spsc_ring.hpp"

namespace platehand::rt {

enum class LogLevel : std::uint8_t { kDebug, kInfo, kWarn, kError };
const char* to_string(LogLevel level) noexcept;

struct RtLogEntry {
  std::int64_t stamp_ns = 0;
  LogLevel level = LogLevel::kInfo;
  std::uint8_t arg_count = 0;
  const char* message = "";  // must point at a string with static storage duration
  double args[4] = {0, 0, 0, 0};
};

class RtLog {
 public:
  static constexpr std::size_t kCapacity = 4096;

  // RT. `message` must be a string literal.
  void record(std::int64_t stamp_ns, LogLevel level, const char* message) noexcept {
    push(RtLogEntry{stamp_ns, level, 0, message, {0, 0, 0, 0}});
  }
  void record(std::int64_t stamp_ns, LogLevel level, const char* message, double a0,
              double a1 = 0.0, double a2 = 0.0, double a3 = 0.0, std::uint8_t count = 1) noexcept {
    push(RtLogEntry{stamp_ns, level, count, message, {a0, a1, a2, a3}});
  }
  // Non-RT: pop one entry.
  bool try_pop(RtLogEntry& out) noexcept { return ring_.try_pop(out); }
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  static std::string format(const RtLogEntry& entry);  // non-RT

 private:
  void push(const RtLogEntry& e) noexcept {
    if (!ring_.try_push(e)) dropped_.fetch_add(1, std::memory_order_relaxed);
  }
  SpscRing<RtLogEntry, kCapacity> ring_;
  std::atomic<std::uint64_t> dropped_{0};
};

// Non-RT thread that drains an RtLog into a sink (stderr by default) every few ms.
class RtLogDrain {
 public:
  using Sink = std::function<void(const RtLogEntry&)>;
  RtLogDrain(RtLog& log, Sink sink, LogLevel min_level = LogLevel::kInfo);
  ~RtLogDrain();  // stops and drains what is left
  RtLogDrain(const RtLogDrain&) = delete;
  RtLogDrain& operator=(const RtLogDrain&) = delete;
  void stop();

 private:
  void drain_once();
  RtLog& log_;
  Sink sink_;
  LogLevel min_level_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace platehand::rt
