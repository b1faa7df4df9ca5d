// MiR REST: the JSON codec (every refusal names its field), the credentials, the params,
// and the driver (cpp-httplib client) against the simulated MiR (cpp-httplib server)
// driving a scripted base, over loopback.
#include <atomic>
#include <chrono>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "config/yaml_reader.hpp"
#include "drivers/mir/mir_driver.hpp"
#include "drivers/mir/mir_json.hpp"
#include "drivers/sim/device_ends/mir_device.hpp"
#include "geometry/se3.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::mir {
namespace {

const char* kStatus = R"({"state_id": 3, "state_text": "Ready", "position": {"x": 3.2, "y": -1.5, "orientation": 90.0},
  "battery_percentage": 77.5, "mission_queue_id": null, "errors": []})";

std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const MirJsonError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(MirJson, StatusIsReadWithItsUnits) {
  const MirStatus s = decode_status(kStatus);
  EXPECT_EQ(s.state_id, 3);
  EXPECT_DOUBLE_EQ(s.x_m, 3.2);
  EXPECT_DOUBLE_EQ(s.orientation_deg, 90.0);
  EXPECT_EQ(s.mission_queue_id, -1);
  EXPECT_TRUE(s.errors.empty());
  const MirStatus back = decode_status(encode_status(s));
  EXPECT_DOUBLE_EQ(back.y_m, -1.5);
  MirStatus with_error = s;
  with_error.errors.push_back("10003: localization lost");
  with_error.mission_queue_id = 12;
  const MirStatus e = decode_status(encode_status(with_error));
  ASSERT_EQ(e.errors.size(), 1u);
  EXPECT_EQ(e.errors[0], "10003: localization lost");
  EXPECT_EQ(e.mission_queue_id, 12);
}

TEST(MirJson, EveryBadBodyIsRefusedNamingTheField) {
  EXPECT_NE(refusal([] { decode_status("<html>login</html>"); }).find("not JSON"), std::string::npos);
  EXPECT_NE(refusal([] { decode_status("[]"); }).find("object"), std::string::npos);
  EXPECT_NE(refusal([] { decode_status(R"({"state_id": 3})"); }).find("state_text"), std::string::npos);
  std::string s = kStatus;
  EXPECT_NE(refusal([&] { decode_status(std::string(s).replace(s.find("3.2"), 3, "\"x\"")); }).find("'x'"), std::string::npos);
  EXPECT_NE(refusal([&] { decode_status(std::string(s).replace(s.find("90.0"), 4, "1e9")); }).find("orientation"),
            std::string::npos);
  EXPECT_NE(refusal([&] { decode_status(std::string(s).replace(s.find("77.5"), 4, "170")); }).find("battery_percentage"),
            std::string::npos);
  EXPECT_NE(refusal([&] { decode_status(std::string(s).replace(s.find("null"), 4, "\"7\"")); }).find("mission_queue_id"),
            std::string::npos);
  EXPECT_NE(refusal([] { decode_queue_entry(R"({"id": 4, "state": "Sleeping"})"); }).find("Sleeping"), std::string::npos);
  EXPECT_NE(refusal([] { decode_queued_id(R"({"id": "four"})"); }).find("'id'"), std::string::npos);
  EXPECT_NE(refusal([] { decode_missions(R"([{"guid": "a"}])"); }).find("'name'"), std::string::npos);
  EXPECT_EQ(decode_queue_entry(R"({"id": 4, "state": "Aborted", "message": "blocked"})").message, "blocked");
  // A real MiR may say "Abort" as well as "Aborted": both end the mission as aborted.
  EXPECT_EQ(decode_queue_entry(R"({"id": 4, "state": "Abort"})").state, MissionState::kAborted);
  EXPECT_EQ(decode_queue_entry(R"({"id": 4, "state": "Aborted"})").state, MissionState::kAborted);
}

TEST(MirJson, RandomBytesAreRefusedOrDecodeIntoFiniteValues) {
  std::mt19937 rng(3);
  const std::string valid = kStatus;
  for (int trial = 0; trial < 5000; ++trial) {
    std::string b = valid;
    for (int i = 0; i < 3; ++i) b[rng() % b.size()] = static_cast<char>(rng() % 128);
    try {
      const MirStatus s = decode_status(b);
      ASSERT_TRUE(std::isfinite(s.x_m) && std::isfinite(s.y_m) && std::isfinite(s.orientation_deg));
    } catch (const MirJsonError&) {
    }
  }
}

TEST(MirJson, CredentialsAreSha256HexThenBase64AsTheRobotExpects) {
  EXPECT_EQ(basic_auth_header("distributor", "distributor"),
            "Basic ZGlzdHJpYnV0b3I6NjJmMmYwZjFlZmYxMGQzMTUyYzk1ZjZmMDU5NjU3NmU0ODJiYjhlNDQ4MDY0MzNmNGNmOTI5NzkyODM0YjAxNA==");
}

TEST(MirParams, BadValuesNameTheirKey) {
  auto message = [](const std::string& text) {
    try {
      (void)parse_mir_params(config::YamlReader::from_text(text, "robot.yaml"), "");
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(message("host: 10.0.0.1").find("user"), std::string::npos);
  EXPECT_NE(message("user: a").find("password_file"), std::string::npos);
  EXPECT_NE(message("user: a\npassword: b\npassword_file: c").find("password_file"), std::string::npos);
  EXPECT_NE(message("user: a\npassword_file: /nonexistent/pw").find("cannot read"), std::string::npos);
  EXPECT_NE(message("user: a\npassword: b\nport: 99999").find("port"), std::string::npos);
  EXPECT_NE(message("user: a\npassword: b\npoll_period_ms: 1").find("poll_period_ms"), std::string::npos);
  EXPECT_NE(message("user: a\npassword: b\nspeed: 1").find("speed"), std::string::npos);
}

// A base that arrives after `polls` motion() calls, touched only by the poll thread.
class ScriptedBase final : public hal::MobileBaseInterface {
 public:
  hal::BaseRequestStatus navigate_to(std::string_view w) override { return go(w == "sealer" ? 2.0 : 0.0, false); }
  hal::BaseRequestStatus dock_at(std::string_view) override { return go(2.0, true); }
  hal::BaseMotion motion() override {
    if (m_.state == hal::BaseMotionState::kMoving && ++polls_ >= 20) {
      m_.state = hal::BaseMotionState::kArrived;
      e_.T_map_base = geometry::make_pose_rpy(target_x_, 1.0, 0, 0, 0, geometry::deg_to_rad(-90));
    }
    return m_;
  }
  hal::BasePoseEstimate pose_estimate() override { return e_; }
  hal::BaseHealth health() override { return {}; }
  hal::BaseBattery battery() override { return {true, charge_.load(), false, 0}; }
  std::atomic<double> charge_{64.5};

 private:
  hal::BaseRequestStatus go(double x, bool) {
    polls_ = 0;
    target_x_ = x;
    m_.state = hal::BaseMotionState::kMoving;
    ++m_.request;
    return hal::BaseRequestStatus::kAccepted;
  }
  hal::BaseMotion m_;
  hal::BasePoseEstimate e_;
  int polls_ = 0;
  double target_x_ = 0.0;
};

class MirLoopback : public ::testing::Test {
 protected:
  void start(const std::string& password = "platehand", double mission_timeout_s = 30.0) {
    config::StationConfig s;
    s.name = "sealer";
    s.vl_marker = "vl_sealer";
    s.navigate_mission = "go to sealer";
    s.dock_mission = "dock at vl_sealer";
    stations_ = {s};
    mir_ = std::make_unique<sim::SimMir>(base_, stations_, sim::SimMirParams{});
    poller_ = std::thread([this] {
      while (!stop_) {
        mir_->poll();
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    });
    MirParams p;
    p.host = "127.0.0.1";
    p.port = mir_->bound_port();
    p.user = "platehand";
    p.password = password;
    p.poll_period_ms = 20;
    p.mission_timeout_s = mission_timeout_s;
    driver_ = std::make_unique<MirBaseDriver>(p, stations_, clock_);
  }
  void TearDown() override {
    driver_.reset();
    stop_ = true;
    if (poller_.joinable()) poller_.join();
  }
  hal::BaseMotion wait() {
    for (int i = 0; i < 500; ++i) {
      const hal::BaseMotion m = driver_->motion();
      if (m.state != hal::BaseMotionState::kMoving) return m;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return driver_->motion();
  }
  rt::MonotonicClock clock_;
  ScriptedBase base_;
  std::vector<config::StationConfig> stations_;
  std::unique_ptr<sim::SimMir> mir_;
  std::unique_ptr<MirBaseDriver> driver_;
  std::thread poller_;
  std::atomic<bool> stop_{false};
};

TEST_F(MirLoopback, AMissionDrivesTheBaseAndTheEstimateCarriesItsBound) {
  start();
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess) << driver_->last_error();
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess) << driver_->last_error();
  ASSERT_EQ(driver_->navigate_to("sealer"), hal::BaseRequestStatus::kAccepted) << driver_->last_error();
  EXPECT_EQ(driver_->navigate_to("sealer"), hal::BaseRequestStatus::kBusy);
  EXPECT_GT(driver_->motion().expected_end_ns, clock_.now_ns()) << "tells the executor when to look again";
  EXPECT_EQ(wait().state, hal::BaseMotionState::kArrived);
  hal::BasePoseEstimate e = driver_->pose_estimate();
  EXPECT_NEAR(e.T_map_base.translation().x(), 2.0, 1e-9);
  EXPECT_NEAR(geometry::rad_to_deg(std::atan2(e.T_map_base.linear()(1, 0), e.T_map_base.linear()(0, 0))), -90.0, 1e-9);
  EXPECT_FALSE(e.docked);
  EXPECT_DOUBLE_EQ(e.position_error_bound_m, 0.050);
  EXPECT_TRUE(mir_->take_docked_stations().empty()) << "a drive is not a dock";
  ASSERT_EQ(driver_->dock_at("vl_sealer"), hal::BaseRequestStatus::kAccepted);
  EXPECT_EQ(wait().state, hal::BaseMotionState::kArrived);
  e = driver_->pose_estimate();
  EXPECT_TRUE(e.docked);
  // platehand hil's fault triggers: each dock that ended Done, once.
  EXPECT_EQ(mir_->take_docked_stations(), std::vector<std::string>{"sealer"});
  EXPECT_TRUE(mir_->take_docked_stations().empty());
  EXPECT_DOUBLE_EQ(e.position_error_bound_m, 0.010);
  EXPECT_EQ(driver_->navigate_to("nowhere"), hal::BaseRequestStatus::kUnknownWaypoint);
  EXPECT_EQ(driver_->dock_at("vl_nowhere"), hal::BaseRequestStatus::kUnknownMarker);
}

// The battery is what /status last said: unknown before the first answer, then the
// robot's own percentage as it changes (the idle health poll reads /status too).
TEST_F(MirLoopback, TheBatteryIsTheRobotsOwnReport) {
  start();
  EXPECT_FALSE(driver_->battery().known) << "nothing is assumed before the robot answers";
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess) << driver_->last_error();
  hal::BaseBattery b = driver_->battery();
  EXPECT_TRUE(b.known);
  EXPECT_DOUBLE_EQ(b.charge_percent, 64.5);
  EXPECT_FALSE(b.charging);
  EXPECT_GT(b.reported_ns, 0);
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess) << driver_->last_error();
  base_.charge_.store(41.0);
  for (int i = 0; i < 400 && driver_->battery().charge_percent != 41.0; ++i) {
    (void)driver_->health();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  b = driver_->battery();
  EXPECT_DOUBLE_EQ(b.charge_percent, 41.0);
}

TEST_F(MirLoopback, AnAbortedMissionFailsTheMotionWithTheRobotsReason) {
  start();
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess);
  mir_->abort_next_mission();
  ASSERT_EQ(driver_->navigate_to("sealer"), hal::BaseRequestStatus::kAccepted);
  const hal::BaseMotion m = wait();
  EXPECT_EQ(m.state, hal::BaseMotionState::kFailed);
  EXPECT_NE(std::string(m.failure_text()).find("path blocked"), std::string::npos) << m.failure_text();
  EXPECT_NE(std::string(m.failure_text()).find("go to sealer"), std::string::npos);
  ASSERT_EQ(driver_->navigate_to("sealer"), hal::BaseRequestStatus::kAccepted) << "a failed mission does not block the next";
  EXPECT_EQ(wait().state, hal::BaseMotionState::kArrived);
}

// A MiR that dies mid-mission fails the motion after max_failed_polls failed polls, long
// before the mission's own timeout, naming the lost link and the last error.
TEST_F(MirLoopback, AMirLostMidMissionFailsTheMotionWithinItsBound) {
  start("platehand", 30.0);
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(driver_->navigate_to("sealer"), hal::BaseRequestStatus::kAccepted);
  stop_ = true;
  poller_.join();
  mir_.reset();  // the robot's web server is gone
  const auto killed = std::chrono::steady_clock::now();
  const hal::BaseMotion m = wait();
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  EXPECT_EQ(m.state, hal::BaseMotionState::kFailed);
  EXPECT_NE(std::string(m.failure_text()).find("is lost during mission 'go to sealer'"), std::string::npos) << m.failure_text();
  EXPECT_NE(std::string(m.failure_text()).find("4 failed polls in a row"), std::string::npos) << m.failure_text();
  EXPECT_LT(took_s, 2.0) << "4 polls of 20 ms against a refused connection";
  EXPECT_GE(driver_->failed_requests(), 4u);
}

// An idle base is watched too: its driver asks for /status every 4 poll periods and
// reports the link lost within the same bound as a mission's polls.
TEST_F(MirLoopback, AMirLostWhileIdleIsFaultedWithinItsBound) {
  start("platehand", 30.0);
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess);
  for (int i = 0; i < 20; ++i) {
    EXPECT_TRUE(driver_->health().ok) << driver_->health().cause_text();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  stop_ = true;
  poller_.join();
  mir_.reset();
  const auto killed = std::chrono::steady_clock::now();
  hal::BaseHealth h;
  while ((h = driver_->health()).ok && std::chrono::steady_clock::now() - killed < std::chrono::seconds(10))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();
  EXPECT_FALSE(h.ok);
  EXPECT_NE(std::string(h.cause_text()).find("MiR link lost: 4 failed requests in a row"), std::string::npos) << h.cause_text();
  EXPECT_LT(took_s, 2.0) << "4 idle polls, 80 ms apart, against a refused connection";
}

TEST_F(MirLoopback, AMissionThatNeverEndsIsDeletedAtItsTimeout) {
  start("platehand", 0.05);
  ASSERT_EQ(driver_->configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(driver_->activate(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(driver_->navigate_to("sealer"), hal::BaseRequestStatus::kAccepted);
  const hal::BaseMotion m = wait();
  EXPECT_EQ(m.state, hal::BaseMotionState::kFailed);
  EXPECT_NE(std::string(m.failure_text()).find("not done within"), std::string::npos) << m.failure_text();
}

TEST_F(MirLoopback, WrongCredentialsAndMissingMissionsAreNamedAtConfigure) {
  start("wrong");
  EXPECT_NE(driver_->configure(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(driver_->last_error().find("refused the credentials"), std::string::npos) << driver_->last_error();
  MirParams p;
  p.host = "127.0.0.1";
  p.port = mir_->bound_port();
  p.user = "platehand";
  p.password = "platehand";
  std::vector<config::StationConfig> other = stations_;
  other[0].dock_mission = "dock somewhere else";
  MirBaseDriver d(p, other, clock_);
  EXPECT_NE(d.configure(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(d.last_error().find("'dock somewhere else' (station sealer)"), std::string::npos) << d.last_error();
}

TEST(MirDriver, NoRobotIsAConfigureErrorNamingTheAddress) {
  rt::MonotonicClock clock;
  MirParams p;
  p.host = "127.0.0.1";
  p.port = 1;
  p.user = "a";
  p.password = "b";
  p.request_timeout_ms = 200;
  MirBaseDriver d(p, {}, clock);
  EXPECT_NE(d.configure(), hal::CallbackReturn::kSuccess);
  EXPECT_NE(d.last_error().find("127.0.0.1:1"), std::string::npos) << d.last_error();
}

}  // namespace
}  // namespace platehand::drivers::mir
