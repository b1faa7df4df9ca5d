#include <cstdio>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/other_buses.hpp"

namespace platehand::drivers::can {
namespace {

TEST(BusSpec, UnknownAndIncompleteSpecsAreErrorsNamingThem) {
  EXPECT_THROW(open_can_bus("serial:/dev/ttyUSB0"), BusError);
  EXPECT_THROW(open_can_bus("socketcan:"), BusError);
  EXPECT_THROW(open_can_bus("log:"), BusError);
  EXPECT_THROW(open_can_bus("udp:10.0.0.1:43113"), BusError);  // not a multicast group
  EXPECT_THROW(open_can_bus("udp:239.1.2.3:0"), BusError);
  EXPECT_THROW(open_can_bus("udp:239.1.2.3:43113@nosuchif0"), BusError);
  try {
    open_can_bus("socketcan:nosuchcan7");
    FAIL();
  } catch (const BusError& e) {
    // Either this kernel has no PF_CAN or the interface is missing: both say so by name.
    EXPECT_NE(std::string(e.what()).find("socketcan:nosuchcan7"), std::string::npos) << e.what();
  }
}

TEST(MemoryBus, TwoEndsTalkAndAThirdIsRefused) {
  auto a = open_can_bus("mem:test-cable");
  auto b = open_can_bus("mem:test-cable");
  EXPECT_THROW(open_can_bus("mem:test-cable"), BusError);
  ASSERT_EQ(a->send(make_frame(0x181, {1, 2})), SendStatus::kOk);
  ASSERT_EQ(a->send(make_frame(0x281, {3})), SendStatus::kOk);
  const std::uint32_t only[] = {0x281};
  b->set_receive_filter(only);
  CanFrame frames[4];
  ASSERT_EQ(b->receive(frames), 1u);
  EXPECT_EQ(frames[0].id, 0x281u);
  EXPECT_EQ(a->receive(frames), 0u);  // a does not hear itself
  CanFrame bad;
  bad.dlc = 9;
  EXPECT_EQ(a->send(bad), SendStatus::kInvalidFrame);
}

TEST(LogReplayBus, ReplaysAndRecordsInCandumpFormat) {
  const std::string in_path = ::testing::TempDir() + "/replay_in.log";
  {
    std::ofstream out(in_path);
    out << "(100.000000) vcan0 064#0B00000000000000\n"
        << "(100.001000) vcan0 001#0B00000000000000 R\n"
        << "\n"
        << "(100.002000) vcan0 002#0000000000000000\n";
  }
  const std::string rec_path = ::testing::TempDir() + "/replay_rec.log";
  {
    auto bus = open_can_bus(BusOptions{"log:" + in_path + ":fast", rec_path, 1 << 16});
    CanFrame frames[8];
    ASSERT_EQ(bus->receive(frames), 3u);
    EXPECT_TRUE(bus->finished());
    EXPECT_EQ(frames[1].id, 0x001u);
    EXPECT_EQ(frames[2].stamp_ns - frames[0].stamp_ns, 2'000'000);
  }  // the recorder flushes on close
  std::ifstream rec(rec_path);
  std::string line;
  int lines = 0;
  while (std::getline(rec, line)) {
    candump::LogLine l;
    EXPECT_EQ(candump::parse_line(line, l), candump::ParseStatus::kOk) << line;
    ++lines;
  }
  EXPECT_EQ(lines, 3);
}

TEST(LogReplayBus, ABadLineIsAnErrorNamingFileAndLine) {
  const std::string path = ::testing::TempDir() + "/bad.log";
  {
    std::ofstream out(path);
    out << "(1.0) vcan0 123#00\n(1.1) vcan0 123#0\n";
  }
  try {
    open_can_bus("log:" + path);
    FAIL();
  } catch (const BusError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":2"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad_data"), std::string::npos) << e.what();
  }
  EXPECT_THROW(open_can_bus("log:/nonexistent/x.log"), BusError);
}

TEST(LogReplayBus, RecordedPaceIsKept) {
  const std::string path = ::testing::TempDir() + "/paced.log";
  {
    std::ofstream out(path);
    out << "(5.000000) vcan0 123#00\n(5.050000) vcan0 123#01\n";
  }
  auto bus = open_can_bus("log:" + path);
  CanFrame frames[4];
  EXPECT_EQ(bus->receive(frames), 1u);  // the first at once, the second 50 ms later
  EXPECT_EQ(bus->receive(frames), 0u);
  std::this_thread::sleep_for(std::chrono::milliseconds(60));
  EXPECT_EQ(bus->receive(frames), 1u);
}

// Error frames change the controller's state as SocketCAN reports it, whichever transport
// carried them (socketcan, or python-can's udp from a simulated controller).
TEST(ErrorFrames, BusOffAndRestartAreAccountedAsSocketCanReportsThem) {
  BusState state = BusState::kActive;
  BusCounters counters;
  CanFrame f;
  f.error = true;
  f.dlc = 8;
  f.id = 0x40;  // CAN_ERR_BUSOFF
  account_error_frame(f, state, counters);
  EXPECT_EQ(state, BusState::kBusOff);
  EXPECT_EQ(counters.bus_off, 1u);
  f.id = 0x04;  // CAN_ERR_CRTL, passive: not out of bus-off by itself
  f.data[1] = 0x10;
  account_error_frame(f, state, counters);
  EXPECT_EQ(state, BusState::kBusOff);
  f.id = 0x100;  // CAN_ERR_RESTARTED
  account_error_frame(f, state, counters);
  EXPECT_EQ(state, BusState::kActive);
  EXPECT_EQ(counters.restarted, 1u);
  EXPECT_EQ(counters.error_frames, 3u);
}

}  // namespace
}  // namespace platehand::drivers::can
