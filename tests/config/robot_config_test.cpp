#include "config/robot_config.hpp"
#include "drivers/sim/world/sim_params.hpp"

#include <fstream>

#include <gtest/gtest.h>

namespace platehand::config {
namespace {

// Expect a ConfigError whose message names the key and says why.
void expect_error(const std::string& yaml, const std::string& key, const std::string& reason_part) {
  try {
    // The sim: block is the simulated world's to parse (drivers/sim); load checks it too.
    (void)drivers::sim::parse_sim_params(load_robot_config_text(yaml, "test.yaml"));
    FAIL() << "expected a ConfigError for " << key;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "test.yaml");
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(reason_part), std::string::npos) << e.what();
  }
}

TEST(RobotConfig, BuiltInDefaultLoads) {
  const RobotConfig c = default_robot_config();
  EXPECT_EQ(c.loop.period_ns, 1'000'000);
  EXPECT_EQ(c.loop.clock, ClockKind::kVirtual);
  EXPECT_EQ(c.rt.policy, rt::RtPolicy::kBestEffort);
  const drivers::sim::SimWorldParams sim = drivers::sim::parse_sim_params(c);
  ASSERT_EQ(sim.cell.boxes.size(), 1u);
  EXPECT_NEAR(sim.cell.boxes[0].size_m.x(), 0.087, 1e-12);
  EXPECT_NEAR(c.robot.probe_radius_m, 0.005, 1e-12);
  EXPECT_NEAR(sim.cell.r1.probe_sphere_radius_m, 0.005, 1e-4);  // the real probe, near its belief
  EXPECT_NEAR(c.touch.approach_speed_mps, 0.010, 1e-12);
}

// The world's truth never falls back to the controller's belief: where the sim: block is
// silent, the world takes its own default. Calibrating the belief (calibrate handeye
// --write, a new vision.camera) must leave the truth it measures where it was.
TEST(RobotConfig, TheWorldsTruthNeverFallsBackToTheBelief) {
  RobotConfig c = default_robot_config();
  c.sim.node.remove("camera_mount");
  c.sim.node.remove("camera");
  c.sim.node.remove("arms");
  const drivers::sim::SimWorldParams before = drivers::sim::parse_sim_params(c);
  EXPECT_TRUE(before.T_R1tool_cam.isApprox(drivers::sim::SimWorldParams::default_camera_mount()));
  // The belief moves (as calibrate handeye --write moves it), and so do the lens and bases.
  c.robot.T_R1tool_cam = Eigen::Isometry3d(Eigen::Translation3d(0.0012, 0.0592, -0.0385));
  c.vision.camera.fx = 640.0;
  c.robot.T_world_R1base.translation().x() += 0.003;
  c.robot.probe_radius_m = 0.006;
  const drivers::sim::SimWorldParams after = drivers::sim::parse_sim_params(c);
  EXPECT_TRUE(after.T_R1tool_cam.isApprox(before.T_R1tool_cam, 1e-15));
  EXPECT_EQ(after.camera.fx, before.camera.fx);
  EXPECT_TRUE(after.cell.r1.T_world_base.isApprox(before.cell.r1.T_world_base, 1e-15));
  EXPECT_EQ(after.cell.r1.probe_sphere_radius_m, before.cell.r1.probe_sphere_radius_m);
}

TEST(RobotConfig, EmptyFileIsAnError) { expect_error("# only a comment\n", "", "empty"); }

TEST(RobotConfig, APartialFileChangesOnlyTheKeysItNames) {
  const RobotConfig base = default_robot_config();
  const RobotConfig c = load_robot_config_text("rt: {policy: \"off\"}\n", "one_line.yaml");
  EXPECT_EQ(c.rt.policy, rt::RtPolicy::kOff);
  // Everything else is the built-in file's, not a code default.
  EXPECT_TRUE(c.robot.T_R1tool_cam.isApprox(base.robot.T_R1tool_cam));
  EXPECT_NEAR(c.robot.T_R1tool_cam.translation().y(), 0.060, 1e-12);
  EXPECT_EQ(c.vision.search_offsets_m.size(), base.vision.search_offsets_m.size());
  EXPECT_TRUE(drivers::sim::parse_sim_params(c).T_R1tool_cam.isApprox(drivers::sim::parse_sim_params(base).T_R1tool_cam));
  // A nested key changes alone.
  const RobotConfig d = load_robot_config_text("touch: {detector: {debounce_samples: 3}}\n", "nested.yaml");
  EXPECT_EQ(d.touch.params.detector.debounce_samples, 3);
  EXPECT_NEAR(d.touch.approach_speed_mps, base.touch.approach_speed_mps, 1e-12);
}

TEST(RobotConfig, AKeyGivenTwiceIsAnError) {
  expect_error("loop: {period_ms: 1}\nloop: {period_ms: 2}\n", "loop", "twice");
  expect_error("touch: {standoff_mm: 8, standoff_mm: 9}\n", "touch.standoff_mm", "twice");
}

TEST(RobotConfig, ADirectoryIsNotAFile) {
  try {
    (void)load_robot_config(::testing::TempDir());
    FAIL() << "a directory loaded";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("directory"), std::string::npos) << e.what();
  }
}

TEST(RobotConfig, NegativePeriodNamesTheKey) { expect_error("loop: {period_ms: -1}", "loop.period_ms", "must be 0.05..20 ms, got -1"); }

TEST(RobotConfig, BoundsThatTheCommandLineAlsoHas) {
  expect_error("loop: {period_ms: 1e9}", "loop.period_ms", "0.05..20 ms");
  expect_error("touch: {approach_speed_mm_s: 1e6}", "touch.approach_speed_mm_s", "100 mm/s");
}

TEST(RobotConfig, UnknownDriverNamesTheKey) {
  expect_error("drivers: {arm: ur5_rtde}", "drivers.arm", "unknown key");
  expect_error("drivers: {r1_ft: {type: sim, peer: nearby}}", "drivers.r1_ft.peer", "must be one of sim, external");
}

TEST(RobotConfig, ZeroSizeBoxNamesTheKey) {
  expect_error(
      "sim:\n  boxes:\n    - {name: a, size_mm: [10, 0, 10], pose_in_world: {xyz_mm: [0, 0, 0]}}\n",
      "sim.boxes[0].size_mm[1]", "must be > 0");
}

TEST(RobotConfig, YamlTypeErrorNamesTheKey) {
  expect_error("loop: {period_ms: fast}", "loop.period_ms", "expected a number");
  expect_error("sim: {arms: {R1: {noise: {position_sigma_mm: [1]}}}}", "sim.arms.R1.noise.position_sigma_mm",
               "expected a number");
  expect_error("sim:\n  boxes:\n    - {name: a, size_mm: [1, 2], pose_in_world: {xyz_mm: [0, 0, 0]}}\n",
               "sim.boxes[0].size_mm", "list of 3");
}

TEST(RobotConfig, UnknownKeysAreErrorsNotIgnored) {
  expect_error("loop: {perod_ms: 1}", "loop.perod_ms", "unknown key");
}

TEST(RobotConfig, OtherRangeChecks) {
  expect_error("rt: {priority: 0}", "rt.priority", "1..99");
  expect_error("rt: {policy: sometimes}", "rt.policy", "enforce");
  expect_error("loop: {clock: wall}", "loop.clock", "one of virtual, real, got 'wall'");
  expect_error("rt: {priority: 2.5}", "rt.priority", "whole number");
  expect_error("loop: {progress_timeout_s: 0}", "loop.progress_timeout_s", "0.1..3600 s");
  expect_error("vision: {frames_per_estimate: 0}", "vision.frames_per_estimate", "1..60");
  expect_error("touch: {detector: {zero_band_fraction: 0.9}}", "touch.detector.zero_band_fraction", "arm_fraction");
  expect_error("sim: {arms: {R2: {probe: {sphere_diameter_mm: 10}}}}", "sim.arms.R2.probe", "only R1");
}

TEST(RobotConfig, MissingFileAndSyntaxErrorAreClear) {
  try {
    load_robot_config("/nonexistent/robot.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/robot.yaml");
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos);
  }
  expect_error("loop: {period_ms: [1, 2}", "", "syntax error at line 1");
}

TEST(RobotConfig, LoadsAFileAndOverrides) {
  const std::string path = ::testing::TempDir() + "/robot_test.yaml";
  std::ofstream(path) << "loop: {period_ms: 2.0}\nsim: {seed: 9}\ntouch: {approach_speed_mm_s: 5}\n";
  const RobotConfig c = load_robot_config(path);
  EXPECT_EQ(c.source, path);
  EXPECT_EQ(c.loop.period_ns, 2'000'000);
  EXPECT_EQ(drivers::sim::parse_sim_params(c).cell.seed, 9u);
  EXPECT_NEAR(c.touch.approach_speed_mps, 0.005, 1e-12);
}

}  // namespace
}  // namespace platehand::config
