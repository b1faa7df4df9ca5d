#include <gtest/gtest.h>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/other_buses.hpp"
#include "fsm/touch_cycle.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "rt/loop.hpp"
#include "drivers/robotous_rft/rft_codec.hpp"
#include "drivers/robotous_rft/rft_driver.hpp"
#include "drivers/sim/device_ends/rft_device.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::robotous_rft {
namespace {

using can::CanFrame;

TEST(RftCodec, CommandFramesAreEightBytesWithTheCommandFirst) {
  const CanFrame f = encode_command(RftIds{}, Command::kSetOutputRate, 8);
  EXPECT_EQ(f.id, kDefaultCommandId);
  EXPECT_EQ(f.dlc, 8);
  EXPECT_EQ(f.data[0], 0x0F);
  EXPECT_EQ(f.data[1], 8);
  for (std::uint8_t b : {0x01, 0x02, 0x03, 0x08, 0x0A, 0x0B, 0x0C, 0x0F, 0x11, 0x12}) EXPECT_TRUE(is_known_command(b)) << int(b);
  EXPECT_FALSE(is_known_command(0x04));
}

TEST(RftCodec, WrenchRoundTripsAtTheSensorResolution) {
  hal::Vector6d w;
  w << 1.23, -4.56, 78.9, 0.0123, -0.456, 1.0;
  const auto reply = encode_wrench_reply(Command::kStartStreaming, w, RftScale{}, 0x05);
  EXPECT_EQ(reply[0], 0x0B);
  EXPECT_EQ(reply[13], 0x05);
  // Big-endian int16: Fx = 1.23 N * 50 = 62 (rounded) -> 0x003E.
  EXPECT_EQ(reply[1], 0x00);
  EXPECT_EQ(reply[2], 62);
  const Wrench back = decode_wrench(reply, RftScale{});
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back.wrench(i), w(i), 0.5 / 50.0 + 1e-12);
  for (int i = 3; i < 6; ++i) EXPECT_NEAR(back.wrench(i), w(i), 0.5 / 2000.0 + 1e-12);
  EXPECT_EQ(back.overload_bits, 0x05);
  // Saturation at the int16 range, never wrap-around.
  hal::Vector6d huge = hal::Vector6d::Constant(1e6);
  EXPECT_NEAR(decode_wrench(encode_wrench_reply(Command::kOneSample, huge, RftScale{}, 0), RftScale{}).wrench(0), 32767 / 50.0, 1e-9);
}

TEST(RftCodec, AssemblerNeverReturnsAHalfNewSample) {
  ReplyAssembler a;
  std::array<std::uint8_t, kReplyBytes> bytes{};
  bytes[0] = 0x0B;
  bytes[1] = 0x11;
  bytes[9] = 0x22;
  const auto frames = encode_reply(RftIds{}, bytes);
  EXPECT_EQ(a.feed(frames[0]), AssembleResult::kPending);
  EXPECT_EQ(a.feed(frames[1]), AssembleResult::kComplete);
  EXPECT_EQ(a.reply(), bytes);
  // Second half alone: an orphan.
  EXPECT_EQ(a.feed(frames[1]), AssembleResult::kOrphanSecond);
  // First half twice: the first sample is dropped.
  EXPECT_EQ(a.feed(frames[0]), AssembleResult::kPending);
  EXPECT_EQ(a.feed(frames[0]), AssembleResult::kMissingSecond);
  // Wrong DLC on a response id: dropped, and the pending half with it.
  CanFrame short_frame = frames[1];
  short_frame.dlc = 7;
  EXPECT_EQ(a.feed(short_frame), AssembleResult::kBadDlc);
  EXPECT_EQ(a.feed(frames[1]), AssembleResult::kOrphanSecond);
  // Unknown ids are not ours.
  EXPECT_EQ(a.feed(can::make_frame(0x123, {1})), AssembleResult::kNotMine);
}

TEST(RftCodec, RateAndCutoffCodes) {
  EXPECT_EQ(output_rate_code(1000), 8);
  EXPECT_EQ(output_rate_code(200), 5);
  EXPECT_FALSE(output_rate_code(250));
  EXPECT_EQ(filter_cutoff_code(0), 0);
  EXPECT_EQ(filter_cutoff_code(50), 6);
  EXPECT_FALSE(filter_cutoff_code(7));
}

// The driver against the simulated sensor on an in-process cable.
struct RftRig {
  rt::VirtualClock clock;
  sim::SimCell cell{sim::default_cell_params()};
  std::unique_ptr<sim::SimRftDevice> device;
  std::unique_ptr<RftDriver> driver;
  explicit RftRig(const std::string& name, RftParams p = {}, sim::SimRftDeviceParams dp = {}) {
    p.bus = "mem:" + name;
    device = std::make_unique<sim::SimRftDevice>(cell, sim::ArmId::kR1, can::open_can_bus(p.bus), dp);
    driver = std::make_unique<RftDriver>(p, clock);
    driver->set_bring_up_pump([this] { device->poll(clock.now_ns()); });
  }
  hal::ForceTorqueState cycle() {
    clock.advance(1'000'000);
    device->poll(clock.now_ns());
    hal::ForceTorqueState s;
    (void)driver->read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s);
    return s;
  }
};

TEST(RftDriver, BringsUpBiasesAndStreamsAtTheLoopRate) {
  RftRig rig("rft-stream");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess) << rig.driver->last_error();
  EXPECT_EQ(rig.driver->product_name(), "RFT80-6A01-SIM");
  EXPECT_EQ(rig.driver->serial_number(), "SIM-000001");
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess) << rig.driver->last_error();
  EXPECT_EQ(rig.device->output_rate_hz(), 1000);
  std::uint64_t last = 0;
  hal::Vector6d sum = hal::Vector6d::Zero();
  for (int i = 0; i < 500; ++i) {
    const auto s = rig.cycle();
    EXPECT_EQ(s.header.sequence, last + 1) << "one new sample per 1 ms cycle";
    last = s.header.sequence;
    sum += s.wrench_sensor;
  }
  EXPECT_TRUE(rig.device->streaming());
  // Biased at activation: the 1.1 N preload is gone, the mean is noise (sigma 0.15 N).
  EXPECT_LT((sum / 500.0).head<3>().norm(), 0.5);
  EXPECT_EQ(rig.driver->counters().dropped_incomplete, 0u);
  ASSERT_EQ(rig.driver->deactivate(), hal::CallbackReturn::kSuccess);
  rig.cycle();
  EXPECT_FALSE(rig.device->streaming());
}

// After a stall the bus holds a burst. One RT read takes at most kMaxFramesPerRead of it
// and leaves the rest for the next cycles, counting each cut-short drain.
TEST(RftDriver, ABurstAfterAStallIsDrainedOverSeveralBoundedCycles) {
  RftRig rig("rft-burst");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  (void)rig.cycle();
  // 150 ms with no read: 150 samples, 300 frames queued.
  for (int i = 0; i < 150; ++i) {
    rig.clock.advance(1'000'000);
    rig.device->poll(rig.clock.now_ns());
  }
  const std::uint64_t before = rig.driver->counters().samples;
  hal::ForceTorqueState s;
  (void)rig.driver->read(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, s);
  EXPECT_EQ(rig.driver->counters().samples - before, kMaxFramesPerRead / 2);
  EXPECT_EQ(rig.driver->counters().drains_cut_short, 1u);
  (void)rig.driver->read(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, s);
  (void)rig.driver->read(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, s);
  EXPECT_EQ(rig.driver->counters().samples - before, 150u);  // every sample came, none lost
  EXPECT_EQ(rig.driver->counters().drains_cut_short, 2u);
  EXPECT_EQ(rig.driver->counters().dropped_incomplete, 0u);
}

TEST(RftDriver, MissingSecondFramesAreDroppedAndTheStreamRepeats) {
  RftRig rig("rft-drop");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  const auto before = rig.cycle();
  rig.device->set_drop_second_frames(true);
  hal::ForceTorqueState s;
  for (int i = 0; i < 10; ++i) s = rig.cycle();
  EXPECT_EQ(s.header.sequence, before.header.sequence) << "no half-new sample";
  EXPECT_GE(rig.driver->counters().dropped_incomplete, 9u);
}

TEST(RftDriver, SilentSensorFailsConfigureWithTheReason) {
  RftParams p;
  p.reply_timeout_ms = 20;
  RftRig rig("rft-silent", p);
  rig.device->set_silent(true);
  EXPECT_EQ(rig.driver->configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(rig.driver->last_error().find("no reply to RFT command 0x01"), std::string::npos) << rig.driver->last_error();
}

TEST(RftDriver, BusOffIsAFaultOfTheStream) {
  RftRig rig("rft-busoff");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  EXPECT_FALSE(rig.cycle().status.bus_fault);
  dynamic_cast<can::MemoryBus&>(rig.device->bus()).inject_bus_state(can::BusState::kBusOff);
  rig.clock.advance(1'000'000);
  hal::ForceTorqueState s;
  EXPECT_EQ(rig.driver->read(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, s), hal::ReturnType::kError);
  EXPECT_TRUE(s.status.bus_fault);
}

// A sensor that falls silent mid-approach: the touch aborts on the stale stream.
TEST(RftDriver, ATouchAbortsWhenTheSensorStopsStreaming) {
  RftRig rig("rft-touch");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  sim::SimArmDriver arm(rig.cell, sim::ArmId::kR1, rig.clock);
  ASSERT_EQ(arm.configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(arm.activate(), hal::CallbackReturn::kSuccess);
  // The device answers inside the cycle, after the arm has advanced the world.
  struct Pumped final : hal::ForceTorqueInterface {
    RftRig& rig;
    explicit Pumped(RftRig& r) : rig(r) {}
    hal::ReturnType read(const hal::CycleInfo& cycle, hal::ForceTorqueState& s) noexcept override {
      rig.device->poll(rig.clock.now_ns());
      return rig.driver->read(cycle, s);
    }
    hal::ReturnType request_bias() noexcept override { return rig.driver->request_bias(); }
  } ft(rig);
  ASSERT_EQ(ft.configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(ft.activate(), hal::CallbackReturn::kSuccess);
  fsm::TouchCycle cycle(arm, ft, fsm::TouchParams{}, 3'000'000, 5'000'000);
  rt::FixedRateLoop loop(rig.clock, 1'000'000);
  fsm::TouchRequest request;
  request.T_base_standoff.translation() = Eigen::Vector3d(0.4, 0.0, 0.3);
  request.T_base_standoff.linear() = Eigen::AngleAxisd(3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix();
  rig.cell.set_arm_pose(sim::ArmId::kR1, request.T_base_standoff, rig.clock.now_ns());
  cycle.request_touch(request);
  for (int i = 0; i < 400 && cycle.routine().state() != fsm::TouchState::kApproach; ++i)
    ASSERT_EQ(loop.run_one_cycle(cycle), hal::ReturnType::kOk);
  ASSERT_EQ(cycle.routine().state(), fsm::TouchState::kApproach);
  rig.device->set_silent(true);
  for (int i = 0; i < 100 && !cycle.last_outputs().finished; ++i)
    ASSERT_EQ(loop.run_one_cycle(cycle), hal::ReturnType::kOk);  // the stale stream is the routine's event
  EXPECT_EQ(cycle.routine().state(), fsm::TouchState::kFailed);
  EXPECT_EQ(cycle.routine().result().failure, fsm::TouchFailure::kStaleStream);
}

TEST(RftDriver, RequestBiasZeroesTheCurrentLoad) {
  RftParams p;
  p.bias_on_activate = false;
  RftRig rig("rft-rebias", p);
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  hal::ForceTorqueState s;
  for (int i = 0; i < 5; ++i) s = rig.cycle();
  EXPECT_NEAR(s.wrench_sensor(2), 1.1, 0.6);  // the preload, unbiased
  ASSERT_EQ(rig.driver->request_bias(), hal::ReturnType::kOk);
  hal::Vector6d sum = hal::Vector6d::Zero();
  for (int i = 0; i < 5; ++i) rig.cycle();
  for (int i = 0; i < 200; ++i) sum += rig.cycle().wrench_sensor;
  EXPECT_LT((sum / 200.0).head<3>().norm(), 0.6);
}

TEST(RftDriver, AMissingBusIsAnErrorNamingIt) {
  RftParams p;
  p.bus = "socketcan:nosuchcan9";
  rt::VirtualClock clock;
  RftDriver d(p, clock);
  EXPECT_EQ(d.configure(), hal::CallbackReturn::kError);
  EXPECT_NE(d.last_error().find("socketcan:nosuchcan9"), std::string::npos);
}

TEST(RftDriver, OverloadBitsReachTheHal) {
  RftParams p;
  p.bias_on_activate = false;
  sim::SimRftDeviceParams dp;
  dp.range[2] = 0.5;  // a tiny Fz range: the 1.1 N preload alone overloads it
  RftRig rig("rft-overload", p, dp);
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  const hal::ForceTorqueState s = rig.cycle();
  EXPECT_EQ(s.status.overload_axes, 1 << 2);
  EXPECT_NEAR(s.wrench_sensor(2), 1.1, 0.6);
  EXPECT_GT(rig.driver->counters().overload_samples, 0u);
}

}  // namespace
}  // namespace platehand::drivers::robotous_rft
