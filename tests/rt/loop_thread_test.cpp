#include "rt/loop_thread.hpp"

#include <chrono>
#include <thread>

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

// Counts cycles; raises event 1 on cycle `event_at`.
class Counter final : public LockstepParticipant {
 public:
  std::uint64_t event_at = 0;
  std::atomic<std::uint64_t> cycles{0};
  hal::ReturnType read(const CycleTime&) noexcept override { return hal::ReturnType::kOk; }
  hal::ReturnType update(const CycleTime& t) noexcept override {
    events_ = (event_at != 0 && t.cycle + 1 == event_at) ? 1u : 0u;
    cycles.fetch_add(1);
    return hal::ReturnType::kOk;
  }
  hal::ReturnType write(const CycleTime&) noexcept override { return hal::ReturnType::kOk; }
  std::uint32_t last_cycle_events() const noexcept override { return events_; }

 private:
  std::uint32_t events_ = 0;
};

TEST(RtLoopThread, VirtualClockRunsExactlyTheGrantedCycles) {
  VirtualClock clock(0);
  Counter c;
  RtLoopThread loop(clock, 1'000'000, c, RtSetupOptions{});
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(c.cycles.load(), 0u);  // parked until time is granted: virtual time stands still
  (void)loop.advance_virtual(10'000'000, 0);
  EXPECT_EQ(c.cycles.load(), 10u);
  EXPECT_EQ(clock.now_ns(), 10'000'000);
  (void)loop.advance_virtual(10'500'000, 0);  // less than a period: no cycle is due
  EXPECT_EQ(c.cycles.load(), 10u);
  loop.stop();
  EXPECT_EQ(loop.stats_summary().cycles, 10u);
}

TEST(RtLoopThread, AGrantEndsAtTheCycleThatRaisesAWantedEvent) {
  VirtualClock clock(0);
  Counter c;
  c.event_at = 7;
  RtLoopThread loop(clock, 1'000'000, c, RtSetupOptions{});
  loop.start();
  const std::uint32_t events = loop.advance_virtual(1'000'000'000, 1u);
  EXPECT_EQ(events, 1u);
  EXPECT_EQ(c.cycles.load(), 7u);
  EXPECT_EQ(clock.now_ns(), 7'000'000);
  loop.stop();
}

// A participant whose update() blocks (a stuck driver) on cycle `block_at` until released.
class Blocker final : public LockstepParticipant {
 public:
  std::uint64_t block_at = 5;
  std::atomic<bool> release{false};
  hal::ReturnType read(const CycleTime&) noexcept override { return hal::ReturnType::kOk; }
  hal::ReturnType update(const CycleTime& t) noexcept override {
    if (t.cycle + 1 == block_at)
      while (!release.load()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return hal::ReturnType::kOk;
  }
  hal::ReturnType write(const CycleTime&) noexcept override { return hal::ReturnType::kOk; }
  std::uint32_t last_cycle_events() const noexcept override { return 0; }
};

TEST(RtLoopThread, AStalledLoopFailsTheGrantWithItsCauseInsteadOfHanging) {
  VirtualClock clock(0);
  Blocker b;
  RtLoopThread loop(clock, 1'000'000, b, RtSetupOptions{});
  loop.set_progress_timeout(std::chrono::milliseconds(200));
  loop.start();
  try {
    (void)loop.advance_virtual(1'000'000'000, 0);
    ADD_FAILURE() << "a stalled loop must not return normally";
  } catch (const LoopStalled& e) {
    EXPECT_NE(std::string(e.what()).find("stopped advancing"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("at loop time 0.00"), std::string::npos) << e.what();  // cycle 5, 1 ms period
  }
  // Still inside the participant's call: stop() says so and leaves the thread joinable
  // (never detached onto memory its owner is about to free).
  EXPECT_FALSE(loop.stop());
  EXPECT_TRUE(loop.abandoned());
  b.release = true;
  EXPECT_TRUE(loop.stop());
  EXPECT_FALSE(loop.abandoned());
}

TEST(RtLoopThread, RealClockCyclesWithoutAnyGrant) {
  MonotonicClock clock;
  Counter c;
  RtSetupOptions rt;
  rt.policy = RtPolicy::kOff;
  RtLoopThread loop(clock, 1'000'000, c, rt);
  loop.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  loop.stop();
  EXPECT_GT(c.cycles.load(), 100u);  // about 200; a loaded machine may lose some
  EXPECT_EQ(loop.heartbeat(), c.cycles.load());
  EXPECT_GT(loop.stats_summary().longest_gap_us, 0.0);
}

}  // namespace
}  // namespace platehand::rt
