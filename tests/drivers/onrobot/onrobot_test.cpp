// OnRobot over Modbus TCP: the register codec, the params, and the driver (libmodbus
// client) against the simulated Compute Box (libmodbus server) over loopback.
#include <chrono>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "config/yaml_reader.hpp"
#include "drivers/onrobot/onrobot_codec.hpp"
#include "drivers/onrobot/onrobot_driver.hpp"
#include "drivers/sim/device_ends/onrobot_device.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::onrobot {
namespace {

TEST(OnRobotCodec, CommandsAreWrittenInTheModelsUnitsAndClampedToItsRanges) {
  hal::GripperCommand c;
  c.width_m = 0.075;
  c.force_n = 20.0;
  CommandRegisters r = encode_command(Model::kRg2, c, rg2::kMaxWidthM);
  ASSERT_EQ(r.count, 3);
  EXPECT_EQ(r.values[rg2::kTargetForce], 200);  // 0.1 N
  EXPECT_EQ(r.values[rg2::kTargetWidth], 750);  // 0.1 mm
  EXPECT_EQ(r.values[rg2::kControl], rg2::kControlGrip);
  c.force_n = 60.0;
  c.width_m = 0.2;
  r = encode_command(Model::kRg2, c, rg2::kMaxWidthM);
  EXPECT_EQ(r.values[rg2::kTargetForce], 400) << "the RG2 grips with 40 N at most";
  EXPECT_EQ(r.values[rg2::kTargetWidth], 1100);
  c.width_m = 0.040;
  c.force_n = 5.0;
  c.speed_mps = 0.45;
  r = encode_command(Model::k2fg7, c, 0.073);
  ASSERT_EQ(r.count, 4);
  EXPECT_EQ(r.values[fg7::kTargetWidth], 400);
  EXPECT_EQ(r.values[fg7::kTargetForce], 20) << "the 2FG7's force is 20..140 N";
  EXPECT_EQ(r.values[fg7::kTargetSpeed], 100);
  EXPECT_EQ(r.values[fg7::kCommand], fg7::kCommandGripExternal);
  c.width_m = std::nan("");
  r = encode_command(Model::k2fg7, c, 0.073);
  EXPECT_EQ(r.values[fg7::kTargetWidth], 0) << "never a NaN converted to a register";
  hal::GripperCommand back;
  const std::uint16_t rg2_regs[] = {200, 750, rg2::kControlGrip};
  ASSERT_TRUE(decode_command(Model::kRg2, rg2_regs, 3, back));
  EXPECT_NEAR(back.width_m, 0.075, 1e-9);
  EXPECT_NEAR(back.force_n, 20.0, 1e-9);
  const std::uint16_t stop[] = {200, 750, rg2::kControlStop};
  EXPECT_FALSE(decode_command(Model::kRg2, stop, 3, back));
}

TEST(OnRobotCodec, StatusBlocksAreReadBitByBitAndImpossibleOnesRefused) {
  RegisterBlock b{};
  b[rg2::kWidth - rg2::kStatusBlockStart] = 855;
  b[rg2::kStatus - rg2::kStatusBlockStart] = rg2::kStatusGripDetected | (1u << 3);
  DeviceStatus s;
  ASSERT_EQ(decode_status(Model::kRg2, b, s), StatusError::kOk);
  EXPECT_NEAR(s.width_m, 0.0855, 1e-9);
  EXPECT_TRUE(s.grip_detected);
  EXPECT_FALSE(s.busy);
  EXPECT_EQ(s.safety_bits, 1u << 3);
  b[rg2::kWidth - rg2::kStatusBlockStart] = 1500;
  EXPECT_EQ(decode_status(Model::kRg2, b, s), StatusError::kWidthOutOfRange);
  RegisterBlock f{};
  f[fg7::kMinExternalWidth - fg7::kStatusBlockStart] = 700;
  f[fg7::kMaxExternalWidth - fg7::kStatusBlockStart] = 10;
  EXPECT_EQ(decode_status(Model::k2fg7, f, s), StatusError::kBadStroke);
  f[fg7::kMinExternalWidth - fg7::kStatusBlockStart] = 10;
  f[fg7::kMaxExternalWidth - fg7::kStatusBlockStart] = 730;
  f[fg7::kExternalWidth - fg7::kStatusBlockStart] = 500;
  f[fg7::kForce - fg7::kStatusBlockStart] = 60;
  f[fg7::kStatus - fg7::kStatusBlockStart] = fg7::kStatusBusy;
  ASSERT_EQ(decode_status(Model::k2fg7, f, s), StatusError::kOk);
  EXPECT_NEAR(s.width_m, 0.050, 1e-9);
  EXPECT_TRUE(s.busy);
  EXPECT_DOUBLE_EQ(s.force_n, 60.0);
  f[fg7::kForce - fg7::kStatusBlockStart] = 60000;
  EXPECT_EQ(decode_status(Model::k2fg7, f, s), StatusError::kForceOutOfRange);
}

TEST(OnRobotCodec, RandomRegistersDecodeIntoPlausibleValuesOrAreRefused) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20000; ++trial) {
    RegisterBlock b;
    for (auto& v : b) v = static_cast<std::uint16_t>(rng() % 3 == 0 ? rng() : rng() % 1200);
    for (Model m : {Model::kRg2, Model::k2fg7}) {
      DeviceStatus s;
      if (decode_status(m, b, s) != StatusError::kOk) continue;
      ASSERT_GE(s.width_m, 0.0);
      ASSERT_LE(s.width_m, s.max_width_m + 0.005);
      ASSERT_LE(s.force_n, 280.0);
    }
  }
}

TEST(OnRobotParams, BadValuesNameTheirKey) {
  auto message = [](const std::string& text) {
    try {
      (void)parse_onrobot_params(config::YamlReader::from_text(text, "robot.yaml"));
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("host: 10.0.0.2").find("model"), std::string::npos);
  EXPECT_NE(message("model: rg6").find("model"), std::string::npos);
  EXPECT_NE(message("model: rg2\nport: 0").find("port"), std::string::npos);
  EXPECT_NE(message("model: rg2\nunit_id: 300").find("unit_id"), std::string::npos);
  EXPECT_NE(message("model: rg2\nresponse_timeout_ms: 1").find("response_timeout_ms"), std::string::npos);
  EXPECT_NE(message("model: 2fg7\nstale_after_ms: 2").find("stale_after_ms"), std::string::npos);
  EXPECT_NE(message("model: rg2\nspeed: 3").find("speed"), std::string::npos);
  EXPECT_EQ(parse_onrobot_params(config::YamlReader::from_text("model: 2fg7", "x")).unit_id, 65);
}

// The cell's fingers behind the simulated Compute Box, polled at 1 kHz by a world thread;
// the driver on the test's thread, as the RT loop would call it.
class OnRobotLoopback : public ::testing::Test {
 protected:
  void start(Model model, sim::OnRobotFingers fingers, Model driver_model, double object_width_m = 0.0) {
    cell_ = std::make_unique<sim::SimCell>(sim::default_cell_params());
    cell_->set_object_between_fingers(object_width_m);  // before the world thread owns the cell
    sim::SimOnRobotParams p;
    p.model = model;
    p.fingers = fingers;
    box_ = std::make_unique<sim::SimOnRobotComputeBox>(*cell_, p);
    world_ = std::thread([this] {
      while (!stop_) {
        box_->poll(clock_.now_ns());
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
    OnRobotParams dp;
    dp.model = driver_model;
    dp.host = "127.0.0.1";
    dp.port = box_->bound_port();
    dp.response_timeout_ms = 50;
    dp.stale_after_ms = 100;
    dp.reconnect_period_ms = 50;
    driver_ = std::make_unique<OnRobotGripperDriver>(dp, clock_);
  }
  void TearDown() override {
    driver_.reset();
    stop_ = true;
    if (world_.joinable()) world_.join();
  }
  // Runs the driver for `seconds`, writing `command` each 1 ms cycle.
  hal::GripperState run(const hal::GripperCommand& command, double seconds,
                        const std::function<bool(const hal::GripperState&)>& until = {}) {
    hal::GripperState s;
    for (int i = 0; i < static_cast<int>(seconds * 1000); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      const hal::CycleInfo info{clock_.now_ns(), 1'000'000};
      (void)driver_->read(info, s);
      (void)driver_->write(info, command);
      if (until && until(s)) break;
    }
    return s;
  }
  rt::MonotonicClock clock_;
  std::unique_ptr<sim::SimCell> cell_;
  std::unique_ptr<sim::SimOnRobotComputeBox> box_;
  std::unique_ptr<OnRobotGripperDriver> driver_;
  std::thread world_;
  std::atomic<bool> stop_{false};
};

TEST_F(OnRobotLoopback, TheRg2ClosesOnThePlateAndReportsTheGrip) {
  start(Model::kRg2, sim::OnRobotFingers::kR2PlateGripper, Model::kRg2, 0.08548);  // a plate between the fingers
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess) << driver_->last_error();
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess) << driver_->last_error();
  hal::GripperCommand open;
  open.width_m = 0.105;
  hal::GripperState s = run(open, 2.0, [](const hal::GripperState& g) { return std::abs(g.width_m - 0.105) < 0.2e-3; });
  EXPECT_NEAR(s.width_m, 0.105, 0.3e-3);
  EXPECT_FALSE(s.grip_detected) << "open, the fingers are clear of the plate";
  hal::GripperCommand grip;
  grip.width_m = 0.075;
  grip.force_n = 20.0;
  s = run(grip, 2.0, [](const hal::GripperState& g) { return g.grip_detected; });
  EXPECT_TRUE(s.grip_detected);
  EXPECT_FALSE(s.fault);
  EXPECT_NEAR(s.width_m, 0.0855, 0.2e-3) << "the fingers stalled on the plate";
  EXPECT_EQ(box_->commands(), 2u) << "each command written once, however many cycles repeat it";
  EXPECT_GT(driver_->counters().status_reads.load(), 20u);
}

TEST_F(OnRobotLoopback, The2fg7HoldsTheProbeTool) {
  start(Model::k2fg7, sim::OnRobotFingers::kR1ToolGripper, Model::k2fg7);
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess) << driver_->last_error();
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess);
  hal::GripperCommand hold;
  hold.width_m = 0.040;
  hold.force_n = 20.0;
  const hal::GripperState s = run(hold, 1.0, [](const hal::GripperState& g) { return g.grip_detected; });
  EXPECT_TRUE(s.grip_detected);
  EXPECT_NEAR(s.width_m, 0.050, 0.2e-3);
}

TEST_F(OnRobotLoopback, ATimeoutALostConnectionAndASafetyStopAreFaultsWithTheirCause) {
  start(Model::kRg2, sim::OnRobotFingers::kR2PlateGripper, Model::kRg2);
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess);
  hal::GripperCommand open;
  open.width_m = 0.105;
  ASSERT_FALSE(run(open, 0.2).fault);
  box_->stall_for_ms(400);
  hal::GripperState s = run(open, 0.3, [](const hal::GripperState& g) { return g.fault; });
  EXPECT_TRUE(s.fault);
  EXPECT_EQ(s.fault_cause, hal::GripperFault::kTimeout);
  s = run(open, 1.5, [](const hal::GripperState& g) { return !g.fault; });
  EXPECT_FALSE(s.fault) << "it recovers when the box answers again: " << hal::to_string(s.fault_cause);

  box_->drop_connection();
  bool saw_lost = false;
  s = run(open, 1.5, [&](const hal::GripperState& g) {
    saw_lost |= g.fault_cause == hal::GripperFault::kConnectionLost;
    return saw_lost && !g.fault;
  });
  EXPECT_TRUE(saw_lost);
  EXPECT_FALSE(s.fault) << "reconnected: " << hal::to_string(s.fault_cause);
  EXPECT_GE(driver_->counters().disconnects.load(), 1u);

  box_->set_safety_bits(1u << 4);
  s = run(open, 0.5, [](const hal::GripperState& g) { return g.fault; });
  EXPECT_EQ(s.fault_cause, hal::GripperFault::kSafety);
  EXPECT_EQ(s.device_error_code, 1u << 4);
}

TEST_F(OnRobotLoopback, AModbusExceptionIsAFaultNamingItsCode) {
  // An RG2 driver against a 2FG7's box: its status block (267..275) is past the 2FG7's
  // registers, and the box answers ILLEGAL DATA ADDRESS (2).
  start(Model::k2fg7, sim::OnRobotFingers::kR1ToolGripper, Model::kRg2);
  EXPECT_NE(driver_->configure(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(driver_->last_error().find("Modbus exception 2"), std::string::npos) << driver_->last_error();
}

TEST(OnRobotDriver, NoComputeBoxIsAConfigureErrorNamingTheAddress) {
  rt::MonotonicClock clock;
  OnRobotParams p;
  p.host = "127.0.0.1";
  p.port = 1;  // nothing listens there
  OnRobotGripperDriver d(p, clock);
  EXPECT_NE(d.configure(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(d.last_error().find("127.0.0.1:1"), std::string::npos) << d.last_error();
}

}  // namespace
}  // namespace platehand::drivers::onrobot
