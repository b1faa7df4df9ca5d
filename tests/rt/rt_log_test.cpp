#include "rt/rt_log.hpp"

#include <mutex>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

TEST(RtLog, FormatsStaticMessageWithNumbers) {
  RtLogEntry e{1'500'000'000, LogLevel::kWarn, 2, "contact force", {12.5, 3.0, 0, 0}};
  EXPECT_EQ(RtLog::format(e), "[rt 1.500000s warn] contact force 12.5, 3");
}

TEST(RtLog, CountsDropsWhenFull) {
  static RtLog log;
  for (std::size_t i = 0; i < RtLog::kCapacity + 10; ++i) log.record(0, LogLevel::kInfo, "x");
  EXPECT_EQ(log.dropped(), 10u);
}

TEST(RtLog, DrainThreadDeliversEverythingFromAnotherThread) {
  static RtLog log;
  std::mutex m;
  std::vector<double> seen;
  {
    RtLogDrain drain(log, [&](const RtLogEntry& e) {
      std::lock_guard<std::mutex> lock(m);
      seen.push_back(e.args[0]);
    }, LogLevel::kInfo);
    std::thread rt([] {
      for (int i = 0; i < 2000; ++i) {
        log.record(i, LogLevel::kInfo, "cycle", static_cast<double>(i));
        if (i % 64 == 0) std::this_thread::yield();
      }
      log.record(0, LogLevel::kDebug, "filtered out");
    });
    rt.join();
  }  // the drain's destructor drains what is left
  std::lock_guard<std::mutex> lock(m);
  ASSERT_EQ(log.dropped(), 0u);
  ASSERT_EQ(seen.size(), 2000u);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_LT(seen[i - 1], seen[i]);
}

}  // namespace
}  // namespace platehand::rt
