#include "rt/cycle_stats.hpp"

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

TEST(LatencyHistogram, QuantilesFromFixedBins) {
  LatencyHistogram h;
  EXPECT_EQ(h.quantile_ns(0.5), 0);
  for (int i = 1; i <= 1000; ++i) h.record(i * 1000);  // 1..1000 us
  EXPECT_EQ(h.count(), 1000u);
  EXPECT_NEAR(h.quantile_ns(0.5), 500'000, 1'000);
  EXPECT_NEAR(h.quantile_ns(0.99), 990'000, 1'000);
  EXPECT_EQ(h.max_ns(), 1'000'000);
}

TEST(LatencyHistogram, CoarseBinsAndOverflowKeepExactMax) {
  LatencyHistogram h;
  h.record(5'000'000);
  h.record(500'000'000);  // beyond the last bin
  EXPECT_EQ(h.max_ns(), 500'000'000);
  EXPECT_EQ(h.quantile_ns(1.0), 500'000'000);
  EXPECT_NEAR(h.quantile_ns(0.5), 5'000'000, 100'000);
  h.record(-5);  // clock weirdness never underflows a bin index
  EXPECT_EQ(h.count(), 3u);
}

TEST(CycleStats, SummaryReportsOverruns) {
  CycleStats s;
  s.record_cycle(10'000, 2'000);
  s.record_overrun(2);
  const CycleStatsSummary sum = s.summary();
  EXPECT_EQ(sum.cycles, 1u);
  EXPECT_EQ(sum.overruns, 1u);
  EXPECT_EQ(sum.missed_cycles, 2u);
  EXPECT_DOUBLE_EQ(sum.wakeup_max_us, 10.0);
  EXPECT_DOUBLE_EQ(sum.exec_p50_us, 2.0);
}

}  // namespace
}  // namespace platehand::rt
