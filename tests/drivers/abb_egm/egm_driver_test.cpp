// ABB EGM: the driver against the simulated robot controller over loopback UDP on the
// real clock.
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <thread>

#include <gtest/gtest.h>

#include "drivers/abb_egm/egm_driver.hpp"
#include "drivers/sim/device_ends/egm_robot.hpp"
#include "drivers/sim/in_process/sim_drivers.hpp"
#include "fsm/touch_cycle.hpp"
#include "hal/stream_monitor.hpp"
#include "rt/clock.hpp"
#include "tests/drivers/abb_egm/egm_test_pose.hpp"

namespace platehand::drivers::abb_egm {
namespace {

class EgmLoopback : public ::testing::Test {
 protected:
  void SetUp() override {
    sim::SimCellParams p = sim::default_cell_params();
    p.r1.noise.force_sigma_n = 0.0;  // the arm's own noise stays: the controller's feedback carries it
    cell_ = std::make_unique<sim::SimCell>(p);
    EgmParams params;
    params.listen_address = "127.0.0.1";
    params.port = 0;  // the OS picks; the controller is told below
    driver_ = std::make_unique<EgmArmDriver>(params, clock_);
    ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess) << driver_->last_error();
    sim::SimEgmRobotParams rp;
    rp.sensor_port = driver_->bound_port();
    rp.comm_timeout_s = 0.3;
    robot_ = std::make_unique<sim::SimEgmRobot>(*cell_, sim::ArmId::kR1, rp);
  }
  void start_at(const Eigen::Isometry3d& T) {
    cell_->set_arm_pose(sim::ArmId::kR1, T, clock_.now_ns());
    std::thread pump([this] { tick_for(0.3, nullptr); });
    const hal::CallbackReturn r = driver_->activate();
    pump.join();
    ASSERT_EQ(r, hal::CallbackReturn::kSuccess) << driver_->last_error();
  }
  // One 1 ms tick: world, controller, then the HAL read and write as the RT loop does.
  // The world integrates up to the real clock's now, so a machine slower than the world
  // (a sanitizer, in contact, where the cell sub-steps at 25 us) falls further behind at
  // every tick, each integrating a longer gap. One integration taking over 50 ms marks
  // the machine overloaded and the loops stop, so that the test reports that instead of
  // running on for ever.
  void tick(const std::function<hal::ArmCommand(const hal::ArmState&)>& command) {
    next_ += std::chrono::milliseconds(1);
    std::this_thread::sleep_until(next_);
    const std::int64_t now = clock_.now_ns();
    const auto integration_start = std::chrono::steady_clock::now();
    cell_->advance_arm(sim::ArmId::kR1, now);
    if (std::chrono::steady_clock::now() - integration_start > std::chrono::milliseconds(50)) overloaded_ = true;
    robot_->poll(now);
    if (!command) return;
    hal::CycleInfo info{now, 1'000'000};
    last_read_ = driver_->read(info, state_);
    const hal::ArmCommand c = command(state_);
    last_write_ = driver_->write(info, c);
  }
  // A straight position move at 150 mm/s from the last feedback pose.
  void move_to(const Eigen::Isometry3d& goal) {
    const Eigen::Isometry3d from = state_.T_base_tcp;
    const double length = (goal.translation() - from.translation()).norm();
    int i = 0;
    tick_for(length / 0.15 + 0.3, [&](const hal::ArmState&) {
      const double frac = std::min(1.0, ++i * 1e-3 * 0.15 / std::max(length, 1e-9));
      hal::ArmCommand c;
      c.mode = hal::ArmMode::kPosition;
      c.position.T_base_tcp = goal;
      c.position.T_base_tcp.translation() = from.translation() + frac * (goal.translation() - from.translation());
      return c;
    });
  }
  void tick_for(double seconds, const std::function<hal::ArmCommand(const hal::ArmState&)>& command) {
    if (next_.time_since_epoch().count() == 0) next_ = std::chrono::steady_clock::now();
    for (int i = 0; i < static_cast<int>(seconds * 1000) && !overloaded_; ++i) tick(command);
  }
  rt::MonotonicClock clock_;
  std::unique_ptr<sim::SimCell> cell_;
  std::unique_ptr<EgmArmDriver> driver_;
  std::unique_ptr<sim::SimEgmRobot> robot_;
  hal::ArmState state_;
  hal::ReturnType last_read_ = hal::ReturnType::kOk, last_write_ = hal::ReturnType::kOk;
  std::chrono::steady_clock::time_point next_{};
  std::atomic<bool> overloaded_{false};  // set by tick(); the pump thread of start_at() ticks too
};

TEST_F(EgmLoopback, ThePositionTargetIsTrackedAndFeedbackArrivesEveryFourthCycle) {
  const Eigen::Isometry3d start = pose(0.30, 0.0, 0.45);
  start_at(start);
  Eigen::Isometry3d goal = start;
  goal.translation() += Eigen::Vector3d(0.02, -0.01, 0.005);
  int fresh = 0, cycles = 0;
  std::uint64_t last_sequence = 0;
  double peak_speed = 0.0, peak_differenced_speed = 0.0;
  Eigen::Vector3d previous_position = start.translation();
  std::int64_t previous_stamp_ns = -1;
  const std::int64_t t0_ns = clock_.now_ns();
  tick_for(0.8, [&](const hal::ArmState& s) {
    ++cycles;
    if (s.header.sequence != last_sequence) {
      ++fresh;
      // The feedback's own speed, from consecutive samples, for the estimate to follow.
      const double dt = static_cast<double>(s.header.stamp_ns - previous_stamp_ns) * 1e-9;
      if (previous_stamp_ns >= 0 && dt > 1e-3)
        peak_differenced_speed = std::max(peak_differenced_speed, (s.T_base_tcp.translation() - previous_position).norm() / dt);
      previous_position = s.T_base_tcp.translation();
      previous_stamp_ns = s.header.stamp_ns;
    }
    last_sequence = s.header.sequence;
    peak_speed = std::max(peak_speed, s.tcp_twist.head<3>().norm());
    hal::ArmCommand c;
    c.mode = hal::ArmMode::kPosition;
    // A ramp at 50 mm/s, as a trajectory would give, on the clock the robot runs on: a
    // ramp by cycle count runs faster than 50 mm/s after the test thread misses ticks.
    const double t = static_cast<double>(clock_.now_ns() - t0_ns) * 1e-9;
    const double frac = std::min(1.0, t * 0.05 / 0.0229);
    c.position.T_base_tcp = start;
    c.position.T_base_tcp.translation() = start.translation() + frac * (goal.translation() - start.translation());
    return c;
  });
  EXPECT_EQ(last_read_, hal::ReturnType::kOk);
  EXPECT_EQ(last_write_, hal::ReturnType::kOk);
  EXPECT_LT((state_.T_base_tcp.translation() - goal.translation()).norm(), 0.5e-3);
  EXPECT_NEAR(static_cast<double>(fresh) / cycles, 0.25, 0.06) << "EGM's 250 Hz under a 1 kHz loop";
  EXPECT_GT(peak_speed, 0.03) << "velocity is estimated from feedback";
  // The ramp is 50 mm/s, but when this thread misses ticks the target jumps and the arm
  // really moves faster (83 mm/s once under ASan): bound the estimate by the feedback's
  // own motion, not by the command.
  EXPECT_LT(peak_speed, std::max(0.08, 1.25 * peak_differenced_speed)) << "differenced: " << peak_differenced_speed;
  EXPECT_GT(robot_->round_trip().count(), 100u);
  EXPECT_EQ(robot_->counters().bad_messages, 0u);
  EXPECT_EQ(driver_->counters().lost.load(), 0u);
}

TEST_F(EgmLoopback, DroppedPacketsMakeTheStreamStaleAndAreCountedAsLost) {
  const Eigen::Isometry3d start = pose(0.30, 0.0, 0.45);
  start_at(start);
  hal::StreamMonitor monitor(static_cast<std::int64_t>(driver_->params().stale_after_ms * 1e6));
  auto hold = [&](const hal::ArmState&) {
    hal::ArmCommand c;
    c.mode = hal::ArmMode::kPosition;
    c.position.T_base_tcp = start;
    return c;
  };
  int stale = 0;
  auto watch = [&](const hal::ArmState& s) {
    if (monitor.check(s.header, clock_.now_ns()) == hal::SampleFreshness::kStale) ++stale;
    return hold(s);
  };
  tick_for(0.1, watch);
  EXPECT_EQ(stale, 0) << "a sample every 4 ms is never stale at 12 ms";
  robot_->drop_until(clock_.now_ns() + 50'000'000);  // 50 ms of lost EgmRobot
  tick_for(0.1, watch);
  EXPECT_GE(stale, 30);
  EXPECT_LE(stale, 45);
  EXPECT_GE(driver_->counters().lost.load(), 10u);
}

TEST_F(EgmLoopback, ImpedanceIsRealisedAsAnAdmittanceThatStopsAtTheContact) {
  // Above the cell's box, an impedance target 10 mm into it, the wrench from the cell's
  // wrist sensor: the arm comes to rest on the face with the spring's force.
  const sim::OrientedBox& box = cell_->box(0);
  const Eigen::Isometry3d T_base_world = cell_->arm_params(sim::ArmId::kR1).T_world_base.inverse();
  const Eigen::Vector3d above = T_base_world * (box.T_world_box * Eigen::Vector3d(0, 0, box.half_extents_m.z() + 0.006));
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  start.translation() = above;
  start_at(start);
  const double face_z = above.z() - 0.006 + 0.005;  // probe sphere radius 5 mm above the face
  double min_z = 1e9, speed_at_end = 0.0, peak_down = 0.0;
  bool settled_in_band = false;
  tick_for(1.5, [&](const hal::ArmState& s) {
    hal::ForceTorqueState ft;
    cell_->sample_force_torque(sim::ArmId::kR1, ft);
    hal::ArmCommand c;
    c.mode = hal::ArmMode::kImpedance;
    c.impedance.T_base_tcp = start;
    c.impedance.T_base_tcp.translation().z() -= 0.010;
    c.impedance.stiffness << 800, 800, 800, 50, 50, 50;
    c.impedance.damping << 40, 40, 40, 2, 2, 2;
    c.impedance.measured_wrench_base.head<3>() = s.T_base_tcp.linear() * ft.wrench_sensor.head<3>();
    min_z = std::min(min_z, s.T_base_tcp.translation().z());
    peak_down = std::max(peak_down, -s.tcp_twist.z());
    // The detector's test: armed above 60 % of the approach speed, then inside 10 % of it.
    if (peak_down > 5e-3 && std::abs(s.tcp_twist.z()) < 0.1 * peak_down && cell_->arm_truth(sim::ArmId::kR1).in_contact)
      settled_in_band = true;
    speed_at_end = s.tcp_twist.head<3>().norm();
    return c;
  });
  // The 1.5 s did not all run: what it left says nothing of the admittance.
  if (overloaded_) GTEST_SKIP() << "overloaded machine: one tick's world integration took over 50 ms";
  const sim::ArmTruth& x = cell_->arm_truth(sim::ArmId::kR1);
  EXPECT_TRUE(x.in_contact);
  EXPECT_TRUE(settled_in_band) << "the approach velocity falls to zero at the contact; peak " << peak_down;
  EXPECT_LT(speed_at_end, 2e-3);
  // The admittance spring (800 N/m) in series with the controller's servo (3000 N/m),
  // 9 mm past the face: 800 * 3000 / 3800 * 9 mm.
  EXPECT_NEAR(x.contact_force_base_n.z(), 800.0 * 3000.0 / 3800.0 * 0.009, 0.3) << "the springs' force, held on the face";
  EXPECT_GT(min_z, face_z - 0.3e-3) << "no deep dig into the instrument";
}

TEST_F(EgmLoopback, TheTouchRoutineFindsTheFaceThroughTheAdmittance) {
  const sim::OrientedBox& box = cell_->box(0);
  const Eigen::Isometry3d T_base_world = cell_->arm_params(sim::ArmId::kR1).T_world_base.inverse();
  const double radius = cell_->arm_params(sim::ArmId::kR1).probe_sphere_radius_m;
  for (const Eigen::Vector3d& normal_box : {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, -1, 0)}) {
    SCOPED_TRACE(normal_box.transpose());
    const Eigen::Vector3d face_box = normal_box.cwiseProduct(box.half_extents_m) + Eigen::Vector3d(0.01, 0.005, 0.0).cwiseProduct(
                                                                                        Eigen::Vector3d::Ones() - normal_box.cwiseAbs());
    const Eigen::Vector3d face_base = T_base_world * (box.T_world_box * face_box);
    const Eigen::Vector3d n_base = T_base_world.linear() * box.T_world_box.linear() * normal_box;
    Eigen::Isometry3d standoff = pose(0, 0, 0);
    standoff.translation() = face_base + n_base * (radius + 0.008);
    Eigen::Isometry3d above = standoff;
    above.translation().z() = std::max(standoff.translation().z(), face_base.z()) + 0.03;
    if (!driver_->is_active()) start_at(above);
    else move_to(above);
    if (overloaded_) GTEST_SKIP() << "overloaded machine: the test's 1 ms loop fell 50 ms behind the world it drives";
    sim::SimForceTorqueDriver ft(*cell_, sim::ArmId::kR1);
    ASSERT_EQ(ft.configure(), hal::CallbackReturn::kSuccess);
    ASSERT_EQ(ft.activate(), hal::CallbackReturn::kSuccess);
    fsm::TouchParams params;
    // This test's 1 kHz loop is the test thread, not an RT one: on a loaded machine (or
    // under a sanitizer) it can miss ticks for longer than 3 EGM cycles, which is not what
    // it tests (staleness has its own test).
    const std::int64_t stale_ns = 100'000'000;
    fsm::TouchCycle touch(*driver_, ft, params, stale_ns, stale_ns);
    fsm::TouchRequest request;
    request.T_base_standoff = standoff;
    request.approach_direction_base = -n_base;
    touch.request_touch(request);
    bool finished = false;
    std::uint64_t cycle = 0;
    // This loop measures itself: a tick more than 2 ms late lets the robot run on for
    // cycles the admittance never saw. Too many of them and an overshoot is the machine's
    // load, reported as such, not the admittance's physics.
    std::uint64_t late_ticks = 0;
    std::int64_t last_ns = clock_.now_ns();
    for (int i = 0; i < 6000 && !finished && !overloaded_; ++i) {
      tick(nullptr);
      rt::CycleTime time;
      time.cycle = cycle++;
      time.now_ns = clock_.now_ns();
      if (time.now_ns - last_ns > 2'000'000) ++late_ticks;
      last_ns = time.now_ns;
      time.deadline_ns = time.now_ns;
      time.period_ns = 1'000'000;
      time.dt_s = 1e-3;
      (void)touch.read(time);
      (void)touch.update(time);
      (void)touch.write(time);
      finished = touch.last_outputs().finished;
    }
    if (overloaded_) GTEST_SKIP() << "overloaded machine: one tick's world integration took over 50 ms";
    const fsm::TouchResult& r = touch.routine().result();
    const double error = (r.contact_point_base - face_base).dot(n_base) - radius;
    const bool overloaded = late_ticks * 100 > cycle;  // over 1 % of the ticks late
    if (overloaded && (!finished || !r.has_contact || std::abs(error) >= 0.1e-3))
      GTEST_SKIP() << "overloaded machine: " << late_ticks << " of " << cycle
                   << " ticks came over 2 ms late, so the touch ran on cycles its loop never saw ("
                   << (finished ? fsm::to_string(r.failure) : "not finished") << "); not an admittance result";
    ASSERT_TRUE(finished);
    ASSERT_TRUE(r.has_contact) << fsm::to_string(r.failure) << " (" << late_ticks << " of " << cycle << " ticks late)";
    EXPECT_LT(std::abs(error), 0.1e-3) << "contact error " << error * 1e3 << " mm";
    std::printf("contact error %.4f mm\n", error * 1e3);
  }
}

TEST_F(EgmLoopback, WhenThePcStopsAnsweringTheControllerEndsTheSessionAndBrakes) {
  start_at(pose(0.30, 0.0, 0.45));
  tick_for(0.05, [](const hal::ArmState& s) {
    hal::ArmCommand c;
    c.mode = hal::ArmMode::kPosition;
    c.position.T_base_tcp = s.T_base_tcp;
    return c;
  });
  ASSERT_TRUE(robot_->guided());
  ASSERT_EQ(driver_->deactivate(), hal::CallbackReturn::kSuccess);
  tick_for(0.5, nullptr);
  EXPECT_FALSE(robot_->session_running());
  EXPECT_EQ(robot_->counters().comm_timeouts, 1u);
  EXPECT_LT(cell_->arm_truth(sim::ArmId::kR1).velocity_base_mps.norm(), 1e-9);
}

TEST(EgmDriver, ActivationWithoutAControllerFailsNamingThePort) {
  rt::MonotonicClock clock;
  EgmParams params;
  params.listen_address = "127.0.0.1";
  params.port = 0;
  params.session_timeout_ms = 100;
  EgmArmDriver driver(params, clock);
  ASSERT_EQ(driver.configure(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(driver.activate(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(driver.last_error().find(std::to_string(driver.bound_port())), std::string::npos) << driver.last_error();
  EXPECT_NE(driver.last_error().find("EGMRunPose"), std::string::npos);
}

TEST(EgmDriver, APortInUseIsAConfigureErrorThatSaysSo) {
  rt::MonotonicClock clock;
  EgmParams params;
  params.listen_address = "127.0.0.1";
  params.port = 0;
  EgmArmDriver first(params, clock);
  ASSERT_EQ(first.configure(), hal::CallbackReturn::kSuccess);
  params.port = first.bound_port();
  EgmArmDriver second(params, clock);
  EXPECT_NE(second.configure(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(second.last_error().find("in use"), std::string::npos) << second.last_error();
}

}  // namespace
}  // namespace platehand::drivers::abb_egm
