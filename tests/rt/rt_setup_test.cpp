#include "rt/rt_setup.hpp"

#include <stdexcept>
#include <thread>

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

TEST(RtSetup, ParsesPolicies) {
  EXPECT_EQ(parse_rt_policy("enforce"), RtPolicy::kEnforce);
  EXPECT_EQ(parse_rt_policy("best_effort"), RtPolicy::kBestEffort);
  EXPECT_THROW(parse_rt_policy("fast"), std::invalid_argument);
}

TEST(RtSetup, RejectsOutOfRangePriority) {
  RtSetupOptions o;
  o.fifo_priority = 120;
  EXPECT_THROW(configure_realtime_thread(o), std::invalid_argument);
}

TEST(RtSetup, BestEffortReportsInsteadOfThrowing) {
  // On a thread of its own so the test runner's thread keeps its policy.
  RtSetupReport report;
  bool threw = false;
  std::thread t([&] {
    RtSetupOptions o;
    o.policy = RtPolicy::kBestEffort;
    o.fifo_priority = 10;
    o.cpu = 0;
    o.lock_memory = false;
    try {
      report = configure_realtime_thread(o);
    } catch (...) {
      threw = true;
    }
  });
  t.join();
  EXPECT_FALSE(threw);
  // Either it worked and was verified by reading it back, or it says why not.
  EXPECT_TRUE(report.fifo_set || !report.failures.empty());
  if (report.fifo_set) {
    EXPECT_EQ(report.fifo_priority, 10);
  }
}

TEST(RtSetup, EnforceThrowsWhenItCannotApply) {
  std::string error;
  std::thread t([&] {
    RtSetupOptions o;
    o.policy = RtPolicy::kEnforce;
    o.cpu = 1000;  // no such CPU on this machine: affinity must fail
    o.lock_memory = false;
    try {
      configure_realtime_thread(o);
    } catch (const std::runtime_error& e) {
      error = e.what();
    }
  });
  t.join();
  EXPECT_NE(error.find("enforce"), std::string::npos) << error;
}

}  // namespace
}  // namespace platehand::rt
