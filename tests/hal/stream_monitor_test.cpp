#include "hal/stream_monitor.hpp"

#include <gtest/gtest.h>

namespace platehand::hal {
namespace {

TEST(StreamMonitor, ClassifiesFreshRepeatedStaleAndMissing) {
  StreamMonitor m(3'000'000);
  EXPECT_EQ(m.check(StreamHeader{0, 0}, 0), SampleFreshness::kNeverReceived);
  EXPECT_EQ(m.check(StreamHeader{1'000'000, 1}, 1'000'000), SampleFreshness::kFresh);
  EXPECT_EQ(m.check(StreamHeader{1'000'000, 1}, 2'000'000), SampleFreshness::kRepeated);
  EXPECT_EQ(m.check(StreamHeader{1'000'000, 1}, 5'000'000), SampleFreshness::kStale);
  EXPECT_EQ(m.check(StreamHeader{5'000'000, 2}, 5'000'000), SampleFreshness::kFresh);
  EXPECT_EQ(m.check(StreamHeader{4'000'000, 1}, 6'000'000), SampleFreshness::kOutOfOrder);
  EXPECT_EQ(m.stale_count(), 1u);
  EXPECT_EQ(m.repeated_count(), 1u);
  EXPECT_EQ(m.out_of_order_count(), 1u);
}

TEST(StreamMonitor, NewSequenceWithOldStampIsStale) {
  StreamMonitor m(3'000'000);
  EXPECT_EQ(m.check(StreamHeader{0, 1}, 10'000'000), SampleFreshness::kStale);
}

}  // namespace
}  // namespace platehand::hal
