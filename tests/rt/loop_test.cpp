#include "rt/loop.hpp"

#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

struct Recorder final : CycleParticipant {
  VirtualClock* clock = nullptr;
  std::vector<std::string> calls;
  std::vector<double> dts;
  std::int64_t work_ns_on_cycle_3 = 0;
  hal::ReturnType update_result = hal::ReturnType::kOk;
  hal::ReturnType read(const CycleTime& t) noexcept override {
    calls.push_back("read");
    dts.push_back(t.dt_s);
    return hal::ReturnType::kOk;
  }
  hal::ReturnType update(const CycleTime& t) noexcept override {
    calls.push_back("update");
    if (t.cycle == 3 && clock) clock->advance(work_ns_on_cycle_3);
    return update_result;
  }
  hal::ReturnType write(const CycleTime&) noexcept override {
    calls.push_back("write");
    return hal::ReturnType::kOk;
  }
};

TEST(FixedRateLoop, RejectsNonPositivePeriod) {
  VirtualClock c;
  EXPECT_THROW(FixedRateLoop(c, 0), std::invalid_argument);
  EXPECT_THROW(FixedRateLoop(c, -1'000'000), std::invalid_argument);
}

TEST(FixedRateLoop, RunsReadUpdateWriteAtAbsoluteDeadlines) {
  VirtualClock c;
  FixedRateLoop loop(c, 1'000'000);
  Recorder r;
  EXPECT_EQ(loop.run(r, 4), LoopExit::kMaxCycles);
  ASSERT_EQ(r.calls.size(), 12u);
  EXPECT_EQ(r.calls[0], "read");
  EXPECT_EQ(r.calls[1], "update");
  EXPECT_EQ(r.calls[2], "write");
  EXPECT_EQ(c.now_ns(), 4'000'000);
  for (double dt : r.dts) EXPECT_DOUBLE_EQ(dt, 0.001);
  EXPECT_EQ(loop.stats().summary().overruns, 0u);
}

TEST(FixedRateLoop, CountsWholeMissedCyclesAndSkipsAhead) {
  VirtualClock c;
  FixedRateLoop loop(c, 1'000'000);
  Recorder r;
  r.clock = &c;
  r.work_ns_on_cycle_3 = 3'500'000;  // cycle 3 takes 3.5 periods
  loop.run(r, 6);
  const CycleStatsSummary s = loop.stats().summary();
  EXPECT_EQ(s.overruns, 1u);
  EXPECT_EQ(s.missed_cycles, 3u);
  // Cycle 3 woke at 4 ms and ended at 7.5 ms; the next deadline is 8 ms, so dt = 4 ms.
  EXPECT_DOUBLE_EQ(r.dts[4], 0.004);
  EXPECT_DOUBLE_EQ(r.dts[5], 0.001);
  EXPECT_EQ(c.now_ns(), 9'000'000);
}

TEST(FixedRateLoop, StopsOnDeactivateAndError) {
  VirtualClock c;
  FixedRateLoop loop(c, 1'000'000);
  Recorder r;
  r.update_result = hal::ReturnType::kDeactivate;
  EXPECT_EQ(loop.run(r, 10), LoopExit::kDeactivated);
  EXPECT_EQ(loop.cycles(), 1u);
  r.update_result = hal::ReturnType::kError;
  r.calls.clear();
  EXPECT_EQ(loop.run(r, 10), LoopExit::kError);
  // write still runs after an update error so the participant can command a safe stop.
  EXPECT_EQ(r.calls.back(), "write");
}

TEST(FixedRateLoop, StopRequestIsHonoured) {
  VirtualClock c;
  FixedRateLoop loop(c, 1'000'000);
  struct Stopper final : CycleParticipant {
    FixedRateLoop* loop;
    hal::ReturnType read(const CycleTime&) noexcept override { return hal::ReturnType::kOk; }
    hal::ReturnType update(const CycleTime& t) noexcept override {
      if (t.cycle == 2) loop->request_stop();
      return hal::ReturnType::kOk;
    }
    hal::ReturnType write(const CycleTime&) noexcept override { return hal::ReturnType::kOk; }
  } s;
  s.loop = &loop;
  EXPECT_EQ(loop.run(s), LoopExit::kStopRequested);
  EXPECT_EQ(loop.cycles(), 3u);
}

}  // namespace
}  // namespace platehand::rt
