#pragma once
// The only ways data crosses between the RT thread and the non-RT side. Each call is
// named after the side that makes it (as ros2_control's RealtimeBuffer names
// writeFromNonRT / readFromRT), so a reader of either side's code sees which end it holds.
// All of them are wait-free on both ends: no mutex or condition variable is reachable
// from the RT thread through them.
#include <cstddef>
#include <cstdint>

#include "rt/latest_mailbox.hpp"
#include "rt/spsc_ring.hpp"

namespace platehand::rt {

// Newest command, non-RT -> RT. The RT side sees only the latest complete value.
template <typename T>
class CommandBuffer {
 public:
  void write_from_non_rt(const T& value) noexcept { box_.publish(value); }
  bool read_from_rt(T& out) noexcept { return box_.read_latest(out); }  // RT; false: nothing new

 private:
  LatestMailbox<T> box_;
};

// Newest device sample, a driver's non-RT I/O thread -> RT (the same mailbox as a
// command: the RT side sees only the latest complete sample).
template <typename T>
using SampleBuffer = CommandBuffer<T>;

// Newest state, RT -> non-RT.
template <typename T>
class StateBuffer {
 public:
  void write_from_rt(const T& value) noexcept { box_.publish(value); }  // RT
  bool read_from_non_rt(T& out) noexcept { return box_.read_latest(out); }

 private:
  LatestMailbox<T> box_;
};

// Events in order, RT -> non-RT. A full ring drops the event and counts it.
template <typename T, std::size_t Capacity>
class EventsFromRt {
 public:
  bool push_from_rt(const T& event) noexcept {  // RT
    if (ring_.try_push(event)) return true;
    ++dropped_;
    return false;
  }
  bool pop_from_non_rt(T& out) noexcept { return ring_.try_pop(out); }
  std::uint64_t dropped() const noexcept { return dropped_; }  // RT-owned; read after the RT thread stopped

 private:
  SpscRing<T, Capacity> ring_;
  std::uint64_t dropped_ = 0;
};

// Edits in order, non-RT -> RT (scene changes the RT side applies between cycles).
template <typename T, std::size_t Capacity>
class EditsToRt {
 public:
  bool push_from_non_rt(const T& edit) noexcept { return ring_.try_push(edit); }  // false: full, retry
  bool pop_from_rt(T& out) noexcept { return ring_.try_pop(out); }               // RT

 private:
  SpscRing<T, Capacity> ring_;
};

}  // namespace platehand::rt
