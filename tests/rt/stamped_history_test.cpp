#include "rt/stamped_history.hpp"

#include <atomic>
#include <chrono>
#include <thread>

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

struct Words {
  double a, b, c;
};
using History = StampedHistory<Words, 8>;

TEST(StampedHistory, FindsTheTwoSamplesAroundAStamp) {
  History h;
  StampedSample<Words> before, after;
  EXPECT_EQ(h.find_from_non_rt(0, before, after), History::Lookup::kEmpty);
  for (int i = 1; i <= 5; ++i) h.push_from_rt(i * 100, Words{1.0 * i, 0, 0});
  ASSERT_EQ(h.find_from_non_rt(250, before, after), History::Lookup::kFound);
  EXPECT_EQ(before.stamp_ns, 200);
  EXPECT_EQ(after.stamp_ns, 300);
  EXPECT_EQ(before.value.a, 2.0);
  EXPECT_EQ(after.value.a, 3.0);
  ASSERT_EQ(h.find_from_non_rt(300, before, after), History::Lookup::kFound);  // on a sample
  EXPECT_LE(before.stamp_ns, 300);
  EXPECT_GE(after.stamp_ns, 300);
  ASSERT_EQ(h.find_from_non_rt(500, before, after), History::Lookup::kFound);  // the newest itself
  EXPECT_EQ(after.stamp_ns, 500);
  ASSERT_EQ(h.find_from_non_rt(510, before, after), History::Lookup::kTooNew);
  EXPECT_EQ(after.stamp_ns, 500);
  EXPECT_EQ(h.find_from_non_rt(99, before, after), History::Lookup::kTooOld);
}

TEST(StampedHistory, KeepsOnlyTheLastCapacitySamplesAndDropsOutOfOrderOnes) {
  History h;
  for (int i = 1; i <= 20; ++i) h.push_from_rt(i * 10, Words{1.0 * i, 0, 0});
  StampedSample<Words> before, after;
  EXPECT_EQ(h.find_from_non_rt(120, before, after), History::Lookup::kTooOld);  // 13..20 are held
  ASSERT_EQ(h.find_from_non_rt(135, before, after), History::Lookup::kFound);
  EXPECT_EQ(before.value.a, 13.0);
  EXPECT_EQ(after.value.a, 14.0);
  h.push_from_rt(150, Words{});  // older than the newest (200): dropped and counted
  EXPECT_EQ(h.out_of_order(), 1u);
  EXPECT_EQ(h.pushed(), 20u);
}

TEST(StampedHistory, AReaderRacingTheWriterNeverSeesATornSample) {
  // Every field equals the stamp: a torn read would mix two samples.
  static StampedHistory<Words, 64> h;
  std::atomic<bool> stop{false};
  std::thread writer([&] {
    for (std::int64_t i = 1; !stop.load(std::memory_order_relaxed); ++i) {
      const double v = static_cast<double>(i);
      h.push_from_rt(i, Words{v, v, v});
    }
  });
  while (h.pushed() < 64) std::this_thread::yield();  // the writer has lapped the ring once
  std::uint64_t found = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (found < 20'000 && std::chrono::steady_clock::now() < deadline) {
    const std::int64_t wanted = static_cast<std::int64_t>(h.pushed()) - 10;
    StampedSample<Words> before, after;
    if (h.find_from_non_rt(wanted, before, after) != StampedHistory<Words, 64>::Lookup::kFound) continue;
    ++found;
    for (const auto* s : {&before, &after}) {
      const double v = static_cast<double>(s->stamp_ns);
      EXPECT_EQ(s->value.a, v);
      EXPECT_EQ(s->value.b, v);
      EXPECT_EQ(s->value.c, v);
    }
    EXPECT_LE(before.stamp_ns, wanted);
    EXPECT_GE(after.stamp_ns, wanted);
  }
  stop.store(true);
  writer.join();
  EXPECT_GT(found, 100u);
}

}  // namespace
}  // namespace platehand::rt
