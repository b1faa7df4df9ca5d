#include "rt/latest_mailbox.hpp"

#include <array>
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

namespace platehand::rt {
namespace {

TEST(LatestMailbox, ReaderSeesOnlyNewValues) {
  LatestMailbox<int> box;
  int v = -1;
  EXPECT_FALSE(box.read_latest(v));
  box.publish(1);
  box.publish(2);
  ASSERT_TRUE(box.read_latest(v));
  EXPECT_EQ(v, 2);  // latest wins
  EXPECT_FALSE(box.read_latest(v));
  box.publish(3);
  ASSERT_TRUE(box.read_latest(v));
  EXPECT_EQ(v, 3);
}

TEST(LatestMailbox, NoTornReadsAndMonotonicUnderConcurrency) {
  // Every field of a value equals its sequence number: a torn read would mix two.
  struct Value {
    std::array<std::uint64_t, 16> fields{};
  };
  static LatestMailbox<Value> box;
  std::atomic<bool> done{false};
  constexpr std::uint64_t kCount = 100'000;
  std::thread writer([&] {
    Value v;
    for (std::uint64_t i = 1; i <= kCount; ++i) {
      v.fields.fill(i);
      box.publish(v);
    }
    done.store(true);
  });
  std::uint64_t last = 0;
  Value v;
  for (;;) {
    const bool writer_finished = done.load();
    if (box.read_latest(v)) {
      for (std::uint64_t f : v.fields) ASSERT_EQ(f, v.fields[0]);
      ASSERT_GT(v.fields[0], last);
      last = v.fields[0];
    } else if (writer_finished) {
      break;  // nothing newer can come
    }
  }
  writer.join();
  EXPECT_EQ(last, kCount);
}

}  // namespace
}  // namespace platehand::rt
