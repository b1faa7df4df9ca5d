#include "rt/spsc_ring.hpp"

#include <cstdint>
#include <thread>

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

TEST(SpscRing, FifoOrderFullAndEmpty) {
  SpscRing<int, 4> ring;
  int v = 0;
  EXPECT_FALSE(ring.try_pop(v));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(i));
  EXPECT_FALSE(ring.try_push(99));  // full: the caller counts the drop
  EXPECT_EQ(ring.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(ring.try_pop(v));
}

TEST(SpscRing, TwoThreadsTransferEverythingInOrder) {
  struct Item {
    std::uint64_t seq;
    std::uint64_t check;
  };
  static SpscRing<Item, 256> ring;
  constexpr std::uint64_t kCount = 200'000;
  std::thread producer([] {
    for (std::uint64_t i = 0; i < kCount;) {
      if (ring.try_push(Item{i, i * 2654435761ULL})) ++i;
    }
  });
  std::uint64_t expected = 0;
  Item item{};
  while (expected < kCount) {
    if (ring.try_pop(item)) {
      ASSERT_EQ(item.seq, expected);
      ASSERT_EQ(item.check, expected * 2654435761ULL);
      ++expected;
    }
  }
  producer.join();
}

}  // namespace
}  // namespace platehand::rt
