#include <gtest/gtest.h>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/other_buses.hpp"
#include "drivers/canopen_gripper/canopen_codec.hpp"
#include "drivers/canopen_gripper/gripper_driver.hpp"
#include "drivers/sim/device_ends/cia402_drive.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::canopen {
namespace {

using can::CanFrame;

TEST(CanopenCodec, StatuswordDecodesEveryState) {
  EXPECT_EQ(decode_drive_state(0x0000), DriveState::kNotReadyToSwitchOn);
  EXPECT_EQ(decode_drive_state(0x0040), DriveState::kSwitchOnDisabled);
  EXPECT_EQ(decode_drive_state(0x0021), DriveState::kReadyToSwitchOn);
  EXPECT_EQ(decode_drive_state(0x0023), DriveState::kSwitchedOn);
  EXPECT_EQ(decode_drive_state(0x0027), DriveState::kOperationEnabled);
  EXPECT_EQ(decode_drive_state(0x0007), DriveState::kQuickStopActive);
  EXPECT_EQ(decode_drive_state(0x000F), DriveState::kFaultReactionActive);
  EXPECT_EQ(decode_drive_state(0x0008), DriveState::kFault);
  // Other bits (target reached, remote, set-point ack) do not change the state.
  EXPECT_EQ(decode_drive_state(0x0027 | kSwTargetReached | kSwRemote | kSwSetPointAcknowledge), DriveState::kOperationEnabled);
  for (DriveState s : {DriveState::kSwitchOnDisabled, DriveState::kReadyToSwitchOn, DriveState::kSwitchedOn,
                       DriveState::kOperationEnabled, DriveState::kQuickStopActive, DriveState::kFault})
    EXPECT_EQ(decode_drive_state(encode_statusword(s)), s);
  EXPECT_EQ(controlword_towards_enabled(DriveState::kSwitchOnDisabled), kCwShutdown);
  EXPECT_EQ(controlword_towards_enabled(DriveState::kReadyToSwitchOn), kCwSwitchOn);
  EXPECT_EQ(controlword_towards_enabled(DriveState::kSwitchedOn), kCwEnableOperation);
  EXPECT_EQ(controlword_towards_enabled(DriveState::kFault), kCwFaultReset);
}

TEST(CanopenCodec, SdoExpeditedRoundTripsAndAbortsDecode) {
  SdoRequest w{false, 0x6072, 0, 300, 2};
  const CanFrame f = encode_sdo_request(5, w);
  EXPECT_EQ(f.id, 0x605u);
  EXPECT_EQ(f.data[0], kSdoDownload2);
  SdoRequest back;
  ASSERT_EQ(decode_sdo_request(f, 5, back), DecodeResult::kOk);
  EXPECT_EQ(back.index, 0x6072);
  EXPECT_EQ(back.value, 300u);
  EXPECT_EQ(back.size, 2);
  EXPECT_EQ(decode_sdo_request(f, 6, back), DecodeResult::kNotMine);
  SdoResponse r;
  r.upload = true;
  r.index = 0x1000;
  r.value = 0x00020192;
  r.size = 4;
  SdoResponse rb;
  ASSERT_EQ(decode_sdo_response(encode_sdo_response(5, r), 5, rb), DecodeResult::kOk);
  EXPECT_TRUE(rb.upload);
  EXPECT_EQ(rb.value, 0x00020192u);
  SdoResponse abort;
  abort.abort = true;
  abort.index = 0x6060;
  abort.abort_code = kAbortValueRange;
  ASSERT_EQ(decode_sdo_response(encode_sdo_response(5, abort), 5, rb), DecodeResult::kOk);
  EXPECT_TRUE(rb.abort);
  EXPECT_EQ(rb.abort_code, kAbortValueRange);
  EXPECT_STREQ(sdo_abort_text(kAbortNoObject), "object does not exist in the object dictionary");
  CanFrame bad = encode_sdo_request(5, w);
  bad.dlc = 4;
  EXPECT_EQ(decode_sdo_request(bad, 5, back), DecodeResult::kBadDlc);
  bad = encode_sdo_request(5, w);
  bad.data[0] = 0x21;  // segmented download: not supported, the server aborts
  EXPECT_EQ(decode_sdo_request(bad, 5, back), DecodeResult::kBadValue);
}

TEST(CanopenCodec, NmtHeartbeatEmcyAndTheirBadForms) {
  NmtRequest n;
  ASSERT_EQ(decode_nmt(encode_nmt(NmtCommand::kStart, 5), n), DecodeResult::kOk);
  EXPECT_EQ(n.command, NmtCommand::kStart);
  EXPECT_EQ(decode_nmt(can::make_frame(0x000, {0x07, 5}), n), DecodeResult::kBadValue);
  EXPECT_EQ(decode_nmt(can::make_frame(0x000, {0x01}), n), DecodeResult::kBadDlc);
  std::uint8_t state = 0;
  ASSERT_EQ(decode_heartbeat(encode_heartbeat(5, NmtState::kOperational), 5, state), DecodeResult::kOk);
  EXPECT_EQ(state, 0x05);
  EXPECT_EQ(decode_heartbeat(can::make_frame(0x705, {0x33}), 5, state), DecodeResult::kBadValue);  // no such NMT state
  EXPECT_EQ(decode_heartbeat(can::make_frame(0x705, {0x05, 0}), 5, state), DecodeResult::kBadDlc);
  Emcy e;
  ASSERT_EQ(decode_emcy(encode_emcy(5, 0x2310, 0x03), 5, e), DecodeResult::kOk);
  EXPECT_EQ(e.error_code, 0x2310);
  EXPECT_EQ(decode_emcy(can::make_frame(0x085, {1, 2}), 5, e), DecodeResult::kBadDlc);
}

TEST(CanopenCodec, PdoPackAndSignedUnpack) {
  PdoMapping m;
  m.objects[0] = {kStatusword, 0, 16};
  m.objects[1] = {kPositionActual, 0, 32};
  m.count = 2;
  EXPECT_EQ(m.bytes(), 6);
  CanFrame f;
  pack_pdo(m, {0x1237, -1234}, f);
  EXPECT_EQ(f.dlc, 6);
  std::array<std::int64_t, 8> v{};
  ASSERT_EQ(unpack_pdo(m, f, v), DecodeResult::kOk);
  EXPECT_EQ(v[0], 0x1237);
  EXPECT_EQ(v[1], -1234);
  f.dlc = 5;
  EXPECT_EQ(unpack_pdo(m, f, v), DecodeResult::kBadDlc);
  EXPECT_EQ(PdoMapping::from_entry(PdoMapping::entry(m.objects[1])).index, kPositionActual);
}

struct GripperRig {
  rt::VirtualClock clock;
  sim::SimCell cell{sim::default_cell_params()};
  std::unique_ptr<sim::SimCia402Drive> drive;
  std::unique_ptr<GripperDriver> driver;
  explicit GripperRig(const std::string& name, GripperParams p = default_gripper_params(), sim::SimCia402Params dp = {}) {
    p.bus = "mem:" + name;
    p.node = 7;
    dp.node = 7;
    drive = std::make_unique<sim::SimCia402Drive>(cell, can::open_can_bus(p.bus), dp);
    driver = std::make_unique<GripperDriver>(p, clock);
    driver->set_bring_up_pump([this] { drive->poll(clock.now_ns()); });
  }
  hal::GripperState cycle(const hal::GripperCommand& c) {
    clock.advance(1'000'000);
    drive->poll(clock.now_ns());
    hal::GripperState s;
    (void)driver->read(hal::CycleInfo{clock.now_ns(), 1'000'000}, s);
    (void)driver->write(hal::CycleInfo{clock.now_ns(), 1'000'000}, c);
    return s;
  }
};

TEST(GripperDriver, BringUpReachesOperationEnabledWithoutMoving) {
  GripperRig rig("grip-up");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess) << rig.driver->last_error();
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess) << rig.driver->last_error();
  EXPECT_EQ(rig.drive->drive_state(), DriveState::kOperationEnabled);
  EXPECT_EQ(rig.drive->nmt_state(), 0x05);
  hal::GripperCommand hold;
  hold.width_m = 0.110;
  const auto s = rig.cycle(hold);
  EXPECT_FALSE(s.fault) << hal::to_string(s.fault_cause);
  EXPECT_NEAR(s.width_m, 0.110, 1e-4);
}

// After a stall the bus holds a burst of TPDOs and heartbeats. One RT read takes at most
// kMaxFramesPerRead of it, counts the cut-short drain, and the next reads catch up.
TEST(GripperDriver, ABurstAfterAStallIsDrainedOverSeveralBoundedCycles) {
  GripperRig rig("grip-burst");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  hal::GripperCommand hold;
  hold.width_m = 0.110;
  (void)rig.cycle(hold);
  const std::uint64_t tpdos_before = rig.driver->counters().tpdos;
  for (int i = 0; i < 1000; ++i) {  // a second with no read
    rig.clock.advance(1'000'000);
    rig.drive->poll(rig.clock.now_ns());
  }
  hal::GripperState s;
  (void)rig.driver->read(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, s);
  EXPECT_EQ(rig.driver->counters().drains_cut_short, 1u);
  EXPECT_LE(rig.driver->counters().tpdos - tpdos_before, kMaxFramesPerRead);
  for (int i = 0; i < 20; ++i) (void)rig.driver->read(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, s);
  const std::uint64_t cut = rig.driver->counters().drains_cut_short;
  (void)rig.cycle(hold);
  EXPECT_EQ(rig.driver->counters().drains_cut_short, cut) << "caught up: a normal cycle drains all";
  EXPECT_FALSE(s.fault) << hal::to_string(s.fault_cause);
}

TEST(GripperDriver, ClosingOnAPlateIsAGripAndOpeningReachesTheTarget) {
  GripperRig rig("grip-plate");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  rig.cell.set_object_between_fingers(0.08548);
  hal::GripperCommand close;
  close.width_m = 0.075;
  close.force_n = 20;
  hal::GripperState s;
  for (int i = 0; i < 800; ++i) s = rig.cycle(close);
  EXPECT_TRUE(s.grip_detected);
  EXPECT_NEAR(s.width_m, 0.08548, 2e-4);
  EXPECT_NEAR(s.force_n, 20.0, 0.5);
  EXPECT_FALSE(s.busy);
  rig.cell.set_object_between_fingers(0.0);
  hal::GripperCommand open;
  open.width_m = 0.105;
  for (int i = 0; i < 800; ++i) s = rig.cycle(open);
  EXPECT_FALSE(s.grip_detected);
  EXPECT_FALSE(s.busy);
  EXPECT_NEAR(s.width_m, 0.105, 6e-4);
  EXPECT_GE(rig.driver->counters().set_points, 2u);
}

TEST(GripperDriver, MissedHeartbeatIsAFault) {
  GripperRig rig("grip-heartbeat");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  hal::GripperCommand hold;
  hold.width_m = 0.11;
  hal::GripperState s;
  for (int i = 0; i < 200; ++i) s = rig.cycle(hold);
  ASSERT_FALSE(s.fault);
  rig.drive->set_silent(true);
  for (int i = 0; i < 200; ++i) s = rig.cycle(hold);  // 150 ms consumer timeout
  EXPECT_TRUE(s.fault);
  EXPECT_EQ(s.fault_cause, hal::GripperFault::kHeartbeatLost);
  EXPECT_EQ(rig.driver->counters().heartbeat_timeouts, 1u);
  // The heartbeat comes back (a drive that was only cut off): the loss clears, counted.
  rig.drive->set_silent(false);
  for (int i = 0; i < 200; ++i) s = rig.cycle(hold);
  EXPECT_FALSE(s.fault) << hal::to_string(s.fault_cause);
  EXPECT_EQ(rig.driver->counters().heartbeats_resumed, 1u);
  EXPECT_EQ(rig.driver->counters().heartbeat_timeouts, 1u);
}

TEST(GripperDriver, BusOffIsAFaultNamedAsSuch) {
  GripperRig rig("grip-busoff");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  hal::GripperCommand hold;
  hold.width_m = 0.11;
  ASSERT_FALSE(rig.cycle(hold).fault);
  dynamic_cast<can::MemoryBus&>(rig.drive->bus()).inject_bus_state(can::BusState::kBusOff);
  const auto s = rig.cycle(hold);
  EXPECT_TRUE(s.fault);
  EXPECT_EQ(s.fault_cause, hal::GripperFault::kBusOff);
}

TEST(GripperDriver, ADriveThatResetsItselfIsAnUnexpectedNmtState) {
  GripperRig rig("grip-reset");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  hal::GripperCommand hold;
  hold.width_m = 0.11;
  ASSERT_FALSE(rig.cycle(hold).fault);
  rig.drive->inject_reset();
  hal::GripperState s;
  for (int i = 0; i < 5; ++i) s = rig.cycle(hold);
  EXPECT_TRUE(s.fault);
  EXPECT_EQ(s.fault_cause, hal::GripperFault::kUnexpectedNmtState);
}

TEST(GripperDriver, WithSyncTheTpdosFollowTheSyncProducer) {
  GripperParams p = default_gripper_params();
  p.sync_period_ms = 2.0;
  GripperRig rig("grip-sync", p);
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess) << rig.driver->last_error();
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess) << rig.driver->last_error();
  rig.cell.set_object_between_fingers(0.08548);
  hal::GripperCommand close;
  close.width_m = 0.075;
  close.force_n = 20;
  const std::uint64_t before = rig.drive->counters().tpdos_sent;
  hal::GripperState s;
  for (int i = 0; i < 800; ++i) s = rig.cycle(close);
  // Two TPDOs per SYNC, one SYNC every 2 ms: about 800 in 800 ms, none in between.
  const std::uint64_t sent = rig.drive->counters().tpdos_sent - before;
  EXPECT_GE(sent, 780u);
  EXPECT_LE(sent, 820u);
  EXPECT_TRUE(s.grip_detected);
}

TEST(GripperDriver, ActivationResetsAFaultedDrive) {
  GripperRig rig("grip-reset-fault");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  rig.drive->inject_fault(0x5530);
  ASSERT_EQ(rig.drive->drive_state(), DriveState::kFault);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess) << rig.driver->last_error();
  EXPECT_EQ(rig.drive->drive_state(), DriveState::kOperationEnabled);
}

TEST(GripperDriver, DriveFaultReportsTheEmcyCode) {
  GripperRig rig("grip-fault");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  rig.drive->inject_fault(0x2310);  // CiA 402: continuous over-current
  hal::GripperCommand hold;
  hold.width_m = 0.11;
  hal::GripperState s;
  for (int i = 0; i < 20; ++i) s = rig.cycle(hold);
  EXPECT_TRUE(s.fault);
  EXPECT_EQ(s.fault_cause, hal::GripperFault::kDeviceFault);
  EXPECT_EQ(s.device_error_code, 0x2310);
}

TEST(GripperDriver, ANonDriveNodeAndABadModeAreRefusedWithTheReason) {
  sim::SimCia402Params dp;
  dp.device_type = 0x00000191;  // CiA 401 I/O module, not a drive
  GripperRig rig("grip-not402", default_gripper_params(), dp);
  EXPECT_EQ(rig.driver->configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(rig.driver->last_error().find("not a CiA 402 drive"), std::string::npos) << rig.driver->last_error();
}

TEST(GripperDriver, SilentNodeFailsConfigureSayingWhatItWaitedFor) {
  GripperParams p = default_gripper_params();
  p.state_timeout_ms = 20;
  GripperRig rig("grip-silent", p);
  rig.drive->set_silent(true);
  EXPECT_EQ(rig.driver->configure(), hal::CallbackReturn::kFailure);
  EXPECT_NE(rig.driver->last_error().find("node 7 sent no boot-up message after NMT reset communication"),
            std::string::npos)
      << rig.driver->last_error();
}

TEST(GripperDriver, UnsafeCommandsAreRejectedAndCounted) {
  GripperRig rig("grip-reject");
  ASSERT_EQ(rig.driver->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(rig.driver->activate(), hal::CallbackReturn::kSuccess);
  hal::GripperCommand c;
  c.width_m = std::nan("");
  EXPECT_EQ(rig.driver->write(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, c), hal::ReturnType::kError);
  c.width_m = 0.5;  // wider than the 110 mm fingers
  EXPECT_EQ(rig.driver->write(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, c), hal::ReturnType::kError);
  c.width_m = 0.05;
  c.force_n = 1000;  // beyond the rated force
  EXPECT_EQ(rig.driver->write(hal::CycleInfo{rig.clock.now_ns(), 1'000'000}, c), hal::ReturnType::kError);
  EXPECT_EQ(rig.driver->counters().rejected_commands, 3u);
}

TEST(SimCia402Drive, SdoServerAbortsWithTheRightCodes) {
  sim::SimCell cell(sim::default_cell_params());
  auto client = can::open_can_bus("mem:drive-od");
  sim::SimCia402Params dp;
  dp.node = 3;
  sim::SimCia402Drive drive(cell, can::open_can_bus("mem:drive-od"), dp);
  auto ask = [&](const SdoRequest& q) {
    EXPECT_EQ(client->send(encode_sdo_request(3, q)), can::SendStatus::kOk);
    drive.poll(0);
    CanFrame frames[8];
    const std::size_t n = client->receive(frames);
    for (std::size_t i = 0; i < n; ++i) {
      SdoResponse r;
      if (decode_sdo_response(frames[i], 3, r) == DecodeResult::kOk) return r;
    }
    ADD_FAILURE() << "no SDO response";
    return SdoResponse{};
  };
  EXPECT_EQ(ask({true, 0x2000, 0, 0, 0}).abort_code, kAbortNoObject);
  EXPECT_EQ(ask({false, kStatusword, 0, 1, 2}).abort_code, kAbortReadOnly);
  EXPECT_EQ(ask({false, kModesOfOperation, 0, 3, 1}).abort_code, kAbortValueRange);
  EXPECT_EQ(ask({false, kMaxTorque, 0, 2000, 2}).abort_code, kAbortValueTooHigh);
  EXPECT_EQ(ask({false, kMaxTorque, 0, 200, 4}).abort_code, kAbortLengthMismatch);
  EXPECT_EQ(ask({true, kStatusword, 4, 0, 0}).abort_code, kAbortNoSubindex);
  EXPECT_EQ(ask({false, kRpdoMapBase, 1, 0x60400010, 4}).abort_code, kAbortDeviceState);  // PDO still valid
  const SdoResponse type = ask({true, kDeviceType, 0, 0, 0});
  EXPECT_FALSE(type.abort);
  EXPECT_EQ(type.value, 0x00020192u);
}

}  // namespace
}  // namespace platehand::drivers::canopen
