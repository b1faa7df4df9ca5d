// SocketCanBus against the real Linux CAN stack. Runs only in the qemu guest that
// tools/vcan-guest boots (this kernel has no PF_CAN); PLATEHAND_VCAN names the vcan.
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/can/socketcan_bus.hpp"

namespace platehand::drivers::can {
namespace {

std::string vcan() {
  const char* v = std::getenv("PLATEHAND_VCAN");
  return v ? v : "vcan0";
}

// Receive until `want` frames arrived or 2 s passed.
std::size_t receive_all(CanBus& bus, CanFrame* out, std::size_t want) {
  std::size_t got = 0;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (got < want && std::chrono::steady_clock::now() < until) {
    got += bus.receive(std::span<CanFrame>(out + got, want - got));
    if (got < want) bus.wait_readable(10'000'000);
  }
  return got;
}

TEST(SocketCanGuest, FramesCrossBetweenSocketsWithKernelStamps) {
  SocketCanBus a(vcan(), 1 << 20), b(vcan(), 1 << 20);
  b.set_receive_filter({});
  CanFrame f = make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
  ASSERT_EQ(a.send(f), SendStatus::kOk);
  CanFrame ext;
  ext.id = 0x1ABCDEF;
  ext.extended = true;
  ext.remote = true;
  ext.dlc = 2;
  ASSERT_EQ(a.send(ext), SendStatus::kOk);
  CanFrame got[2];
  ASSERT_EQ(receive_all(b, got, 2), 2u);
  EXPECT_EQ(got[0].id, 0x123u);
  EXPECT_EQ(got[0].data[3], 0xEF);
  EXPECT_GT(got[0].stamp_ns, 1'000'000'000LL * 1'000'000);  // a CLOCK_REALTIME kernel stamp
  EXPECT_TRUE(got[1].extended);
  EXPECT_TRUE(got[1].remote);
  EXPECT_EQ(got[1].id, 0x1ABCDEFu);
  CanFrame none[1];
  EXPECT_EQ(a.receive(none), 0u) << "a raw socket does not hear itself";
}

TEST(SocketCanGuest, TheFilterPassesOnlyRegisteredIds) {
  SocketCanBus a(vcan(), 1 << 20), b(vcan(), 1 << 20);
  const std::uint32_t ids[] = {0x181, 0x701};
  b.set_receive_filter(ids);
  for (std::uint32_t id : {0x100u, 0x181u, 0x182u, 0x701u, 0x7FFu}) ASSERT_EQ(a.send(make_frame(id, {1})), SendStatus::kOk);
  CanFrame got[8];
  ASSERT_EQ(receive_all(b, got, 2), 2u);
  EXPECT_EQ(got[0].id, 0x181u);
  EXPECT_EQ(got[1].id, 0x701u);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(b.receive(got), 0u);
}

TEST(SocketCanGuest, ABurstOfAThousandFramesIsNotDropped) {
  SocketCanBus a(vcan(), 1 << 20), b(vcan(), 1 << 20);
  b.set_receive_filter({});
  EXPECT_GE(b.receive_buffer_bytes(), 1 << 20) << "SO_RCVBUFFORCE should pass rmem_max as root";
  int sent = 0;
  for (int i = 0; i < 1000; ++i)
    if (a.send(make_frame(0x200 + (i % 16), {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(i >> 8)})) ==
        SendStatus::kOk)
      ++sent;
  std::vector<CanFrame> got(1000);
  EXPECT_EQ(receive_all(b, got.data(), 1000), static_cast<std::size_t>(sent));
  EXPECT_EQ(sent + static_cast<int>(a.counters().tx_queue_full), 1000);
  EXPECT_EQ(b.counters().rx_kernel_drops, 0u);
  for (int i = 0; i < sent; ++i) ASSERT_EQ(got[static_cast<std::size_t>(i)].data[0], static_cast<std::uint8_t>(i));
}

TEST(SocketCanGuest, BusOffAndRestartErrorFramesSetTheBusState) {
  SocketCanBus bus(vcan(), 1 << 20);
  // Inject controller error frames as a CAN driver would raise them.
  const int raw = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  ASSERT_GE(raw, 0);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(if_nametoindex(vcan().c_str()));
  ASSERT_EQ(bind(raw, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  can_frame ef{};
  ef.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  ef.len = CAN_ERR_DLC;
  ASSERT_EQ(::write(raw, &ef, sizeof(ef)), static_cast<ssize_t>(sizeof(ef)));
  CanFrame got[1];
  ASSERT_EQ(receive_all(bus, got, 1), 1u);
  EXPECT_TRUE(got[0].error);
  EXPECT_EQ(bus.state(), BusState::kBusOff);
  EXPECT_EQ(bus.counters().bus_off, 1u);
  ef.can_id = CAN_ERR_FLAG | CAN_ERR_RESTARTED;
  ASSERT_EQ(::write(raw, &ef, sizeof(ef)), static_cast<ssize_t>(sizeof(ef)));
  ASSERT_EQ(receive_all(bus, got, 1), 1u);
  EXPECT_EQ(bus.state(), BusState::kActive);
  ef.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  ef.data[1] = CAN_ERR_CRTL_TX_PASSIVE;
  ASSERT_EQ(::write(raw, &ef, sizeof(ef)), static_cast<ssize_t>(sizeof(ef)));
  ASSERT_EQ(receive_all(bus, got, 1), 1u);
  EXPECT_EQ(bus.state(), BusState::kErrorPassive);
  ::close(raw);
}

TEST(SocketCanGuest, AMissingInterfaceIsNamed) {
  try {
    SocketCanBus bus("nosuchcan3", 1 << 16);
    FAIL();
  } catch (const BusError& e) {
    EXPECT_NE(std::string(e.what()).find("no network interface 'nosuchcan3'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace platehand::drivers::can
