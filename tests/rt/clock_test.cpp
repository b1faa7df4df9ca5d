#include "rt/clock.hpp"

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

TEST(VirtualClock, JumpsToDeadlineInstantlyAndNeverBackwards) {
  VirtualClock c(100);
  c.sleep_until(1'000'000);
  EXPECT_EQ(c.now_ns(), 1'000'000);
  c.sleep_until(500);
  EXPECT_EQ(c.now_ns(), 1'000'000);
  c.advance(5);
  EXPECT_EQ(c.now_ns(), 1'000'005);
  EXPECT_TRUE(c.is_virtual());
}

TEST(MonotonicClock, SleepsUntilAbsoluteDeadline) {
  MonotonicClock c;
  const std::int64_t deadline = c.now_ns() + 2'000'000;
  c.sleep_until(deadline);
  EXPECT_GE(c.now_ns(), deadline);
  EXPECT_FALSE(c.is_virtual());
}

}  // namespace
}  // namespace platehand::rt
