#include "drivers/can/candump_log.hpp"

#include <gtest/gtest.h>

namespace platehand::drivers::can {
namespace {

using candump::LogLine;
using candump::ParseStatus;

TEST(CandumpLog, ParsesStandardExtendedRemoteAndErrorFrames) {
  LogLine l;
  ASSERT_EQ(candump::parse_line("(1436509052.249713) vcan0 123#11223344", l), ParseStatus::kOk);
  EXPECT_EQ(l.frame.id, 0x123u);
  EXPECT_FALSE(l.frame.extended);
  EXPECT_EQ(l.frame.dlc, 4);
  EXPECT_EQ(l.frame.data[3], 0x44);
  EXPECT_EQ(l.frame.stamp_ns, 1436509052249713000LL);
  EXPECT_EQ(l.interface_name, "vcan0");
  ASSERT_EQ(candump::parse_line("(0.5) can1 1ABCDEF0#", l), ParseStatus::kOk);
  EXPECT_TRUE(l.frame.extended);
  EXPECT_EQ(l.frame.id, 0x1ABCDEF0u);
  EXPECT_EQ(l.frame.dlc, 0);
  ASSERT_EQ(candump::parse_line("(1.000000) can0 701#R1 R", l), ParseStatus::kOk);
  EXPECT_TRUE(l.frame.remote);
  EXPECT_EQ(l.frame.dlc, 1);
  EXPECT_EQ(l.direction, 'R');
  ASSERT_EQ(candump::parse_line("(1.0) can0 20000040#0000000000000000", l), ParseStatus::kOk);
  EXPECT_TRUE(l.frame.error);
  EXPECT_EQ(l.frame.id, 0x40u);  // bus-off
}

TEST(CandumpLog, RejectsBadLinesWithTheirReason) {
  LogLine l;
  EXPECT_EQ(candump::parse_line("", l), ParseStatus::kEmpty);
  EXPECT_EQ(candump::parse_line("# a comment", l), ParseStatus::kEmpty);
  EXPECT_EQ(candump::parse_line("1.0 can0 123#00", l), ParseStatus::kBadTimestamp);
  EXPECT_EQ(candump::parse_line("(1.x) can0 123#00", l), ParseStatus::kBadTimestamp);
  EXPECT_EQ(candump::parse_line("(1.0)can0 123#00", l), ParseStatus::kBadInterface);
  EXPECT_EQ(candump::parse_line("(1.0) can0 12#00", l), ParseStatus::kBadId);
  EXPECT_EQ(candump::parse_line("(1.0) can0 800#00", l), ParseStatus::kBadId);
  EXPECT_EQ(candump::parse_line("(1.0) can0 12G#00", l), ParseStatus::kBadId);
  EXPECT_EQ(candump::parse_line("(1.0) can0 123#0", l), ParseStatus::kBadData);
  EXPECT_EQ(candump::parse_line("(1.0) can0 123#001122334455667788", l), ParseStatus::kBadData);
  EXPECT_EQ(candump::parse_line("(1.0) can0 123#zz", l), ParseStatus::kBadData);
  EXPECT_EQ(candump::parse_line("(1.0) can0 123##100", l), ParseStatus::kFdFrame);
  EXPECT_EQ(candump::parse_line("(1.0) can0 123#00 extra", l), ParseStatus::kTrailing);
}

TEST(CandumpLog, FormatRoundTripsThroughTheParser) {
  CanFrame f = make_frame(0x581, {0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00});
  char buf[candump::kMaxLineBytes];
  const std::size_t n = candump::format_line(f, "vcan0", 12'000'345'678LL, buf);
  ASSERT_GT(n, 0u);
  EXPECT_EQ(std::string(buf, n), "(0000000012.000345) vcan0 581#4300100092010200\n");
  LogLine l;
  ASSERT_EQ(candump::parse_line(std::string_view(buf, n), l), ParseStatus::kOk);
  EXPECT_EQ(l.frame.id, f.id);
  EXPECT_EQ(l.frame.data, f.data);
  CanFrame e;
  e.id = 0x1234567;
  e.extended = true;
  e.remote = true;
  e.dlc = 3;
  ASSERT_GT(candump::format_line(e, "can0", 0, buf), 0u);
  EXPECT_EQ(std::string(buf, candump::format_line(e, "can0", 0, buf)), "(0000000000.000000) can0 01234567#R3\n");
  char tiny[8];
  EXPECT_EQ(candump::format_line(f, "vcan0", 0, tiny), 0u);
}

}  // namespace
}  // namespace platehand::drivers::can
