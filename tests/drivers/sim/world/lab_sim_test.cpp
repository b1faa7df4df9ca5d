#include <utility>

#include <gtest/gtest.h>

#include "drivers/sim/referee/placement_judge.hpp"
#include "drivers/sim/world/sim_instrument.hpp"

namespace platehand::drivers::sim {
namespace {

using S = InstrumentState;
using C = InstrumentCommand;

TEST(SimInstrument, EveryStateCommandPair) {
  // Accepted transitions (SiLA labware transfer + Run); everything else is rejected unchanged.
  auto accepted = [](S s, C c) -> int {
    if (c == C::kReportFault) return static_cast<int>(S::kFault);
    if (c == C::kReset) return s == S::kFault ? static_cast<int>(S::kIdle) : -1;
    if (s == S::kIdle && c == C::kPrepareForInput) return static_cast<int>(S::kReadyForInput);
    if (s == S::kReadyForInput && c == C::kLabwareDelivered) return static_cast<int>(S::kLoaded);
    if (s == S::kReadyForInput && c == C::kPrepareForInput) return static_cast<int>(S::kReadyForInput);  // a retry
    if (s == S::kReadyForOutput && c == C::kPrepareForOutput) return static_cast<int>(S::kReadyForOutput);
    if (s == S::kLoaded && c == C::kStartRun) return static_cast<int>(S::kRunning);
    if (s == S::kLoaded && c == C::kPrepareForOutput) return static_cast<int>(S::kReadyForOutput);
    if (s == S::kRunning && c == C::kRunFinished) return static_cast<int>(S::kLoaded);
    if (s == S::kReadyForOutput && c == C::kLabwareRemoved) return static_cast<int>(S::kIdle);
    return -1;
  };
  for (int si = 0; si < kInstrumentStateCount; ++si)
    for (int ci = 0; ci < kInstrumentCommandCount; ++ci) {
      const auto s = static_cast<S>(si);
      const auto c = static_cast<C>(ci);
      const InstrumentStepResult r = instrument_step(s, c);
      const int want = accepted(s, c);
      if (want < 0) {
        EXPECT_EQ(r.error, InstrumentError::kWrongState) << to_string(s) << " " << to_string(c);
        EXPECT_EQ(r.state, s);
      } else {
        EXPECT_EQ(r.error, InstrumentError::kNone) << to_string(s) << " " << to_string(c);
        EXPECT_EQ(static_cast<int>(r.state), want);
      }
    }
}

TEST(SimInstrument, RunTakesItsConfiguredTime) {
  SimInstrument i(60.0);
  ASSERT_EQ(i.command(C::kPrepareForInput, 0), InstrumentError::kNone);
  ASSERT_EQ(i.command(C::kLabwareDelivered, 1), InstrumentError::kNone);
  ASSERT_EQ(i.command(C::kStartRun, 10), InstrumentError::kNone);
  i.tick(69.9);
  EXPECT_EQ(i.state(), S::kRunning);
  EXPECT_EQ(i.command(C::kPrepareForOutput, 69.9), InstrumentError::kWrongState);
  i.tick(70.0);
  EXPECT_EQ(i.state(), S::kLoaded);
}

TEST(SimInstrument, AStoreHandsOutAndTakesInPlatesByPosition) {
  SimInstrument store(0.0, 4, true);
  store.set_slot_full(2, true);
  EXPECT_EQ(store.command(C::kPrepareForOutput, 0, 1), InstrumentError::kNoSuchPosition);  // empty
  EXPECT_EQ(store.command(C::kPrepareForOutput, 0, 4), InstrumentError::kNoSuchPosition);  // out of range
  EXPECT_EQ(store.command(C::kPrepareForOutput, 0, -1), InstrumentError::kNoSuchPosition);
  EXPECT_EQ(store.state(), S::kIdle);
  ASSERT_EQ(store.command(C::kPrepareForOutput, 0, 2), InstrumentError::kNone);
  EXPECT_EQ(store.state(), S::kReadyForOutput);
  EXPECT_EQ(store.command(C::kPrepareForOutput, 0, 2), InstrumentError::kNone);  // again, after a pick given up
  store.set_slot_full(3, true);
  EXPECT_EQ(store.command(C::kPrepareForOutput, 0, 3), InstrumentError::kWrongState);  // slot 2's plate is out
  ASSERT_EQ(store.command(C::kLabwareRemoved, 0), InstrumentError::kNone);
  EXPECT_EQ(store.state(), S::kIdle);
  EXPECT_EQ(store.slots_full(), 0b1000u);
  EXPECT_EQ(store.command(C::kPrepareForInput, 0, 3), InstrumentError::kNoSuchPosition);  // full
  ASSERT_EQ(store.command(C::kPrepareForInput, 0, 0), InstrumentError::kNone);
  ASSERT_EQ(store.command(C::kLabwareDelivered, 0), InstrumentError::kNone);
  EXPECT_EQ(store.state(), S::kIdle);  // into slot 0; the nest is free again
  EXPECT_EQ(store.slots_full(), 0b1001u);
  EXPECT_EQ(store.command(C::kStartRun, 0), InstrumentError::kWrongState);  // a store does not run
}

TEST(SimInstrument, AProcessorHasPositionZeroOnly) {
  SimInstrument sealer(60.0);
  EXPECT_EQ(sealer.command(C::kPrepareForInput, 0, 1), InstrumentError::kNoSuchPosition);
  EXPECT_EQ(sealer.state(), S::kIdle);
  EXPECT_EQ(sealer.command(C::kPrepareForInput, 0, 0), InstrumentError::kNone);
}

NestPocket nest() {
  NestPocket n;
  n.T_world_nest = Eigen::Isometry3d(Eigen::Translation3d(0.5, 0.1, 0.2)) * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ());
  n.pocket_x_m = 0.1288;
  n.pocket_y_m = 0.0865;
  n.chamfer_m = 0.002;
  return n;
}

Eigen::Isometry3d plate_at(const NestPocket& n, double dx, double dy, double yaw) {
  return n.T_world_nest * Eigen::Translation3d(dx, dy, 0.5 * kPlateHeightM + 0.001) * Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ());
}

TEST(PlacementJudge, ScoresLikeTheStudy) {
  const NestPocket n = nest();
  EXPECT_EQ(judge_placement(n, plate_at(n, 0, 0, 0)).score, 1.0);               // seated
  EXPECT_EQ(judge_placement(n, plate_at(n, 0.0015, -0.001, 0)).score, 1.0);     // the chamfer guides it in
  const PlacementOutcome minor = judge_placement(n, plate_at(n, 0.003, 0, 0));   // 2.5 mm into the wall
  EXPECT_EQ(minor.score, 0.5);
  EXPECT_STREQ(minor.label(), "minor_misalignment");
  const PlacementOutcome bad = judge_placement(n, plate_at(n, 0, 0.006, 0));
  EXPECT_EQ(bad.score, 0.0);
  EXPECT_GT(bad.wall_penetration_m, 0.004);
  // A failed placement stays where the physics put it: on the lip, not in the seat.
  EXPECT_GT((n.T_world_nest.inverse() * bad.T_world_plate_final).translation().z(), 0.5 * kPlateHeightM + 0.002);
  EXPECT_EQ(judge_placement(n, plate_at(n, 0, 0, 0.08)).score, 0.0);  // a 4.6 deg twist jams the corners
  EXPECT_NEAR(judge_placement(n, plate_at(n, 0.0004, 0.0002, 0)).dx_m, 0.0004, 1e-9);
}

// Placements that touch no wall but are not seated either.
TEST(PlacementJudge, ScoresZeroWhenNotReallySeated) {
  const NestPocket n = nest();
  const PlacementOutcome beside = judge_placement(n, plate_at(n, 0.150, 0, 0));
  EXPECT_EQ(beside.score, 0.0);
  EXPECT_STREQ(beside.reason, "footprint past the pocket edge and its chamfer");
  EXPECT_EQ(judge_placement(n, plate_at(n, 0, -0.150, 0)).score, 0.0);
  const PlacementOutcome high = judge_placement(n, n.T_world_nest * Eigen::Translation3d(0, 0, 0.5 * kPlateHeightM + 0.200));
  EXPECT_EQ(high.score, 0.0);
  EXPECT_STREQ(high.reason, "released too high above the seat");
  EXPECT_NEAR(high.release_height_m, 0.200, 1e-9);
  const PlacementOutcome quarter = judge_placement(n, plate_at(n, 0, 0, 1.5707963));
  EXPECT_EQ(quarter.score, 0.0);
  EXPECT_STREQ(quarter.reason, "turned further than the chamfer corrects");
  EXPECT_EQ(judge_placement(n, plate_at(n, 0, 0, 3.14159265)).score, 0.0);  // A1 in the wrong corner
  EXPECT_EQ(judge_placement(n, plate_at(n, 0, 0, 0)).score, 1.0);  // 1 mm above the seat still seats
}

// The plate's full pose against the seat: a tilt or a flip shows in no single coordinate
// of the centre, and a plate pushed into the seat is a crash, not a placement.
TEST(PlacementJudge, JudgesTheFullPoseUpsideDownTiltedAndOverInserted) {
  const NestPocket n = nest();
  auto at = [&](double z_above_seat_mm, double roll, double pitch) {
    return n.T_world_nest * Eigen::Translation3d(0, 0, 0.5 * kPlateHeightM + z_above_seat_mm * 1e-3) *
           Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY());
  };
  const PlacementOutcome flipped = judge_placement(n, at(0.0, 3.14159265, 0.0));
  EXPECT_EQ(flipped.score, 0.0);
  EXPECT_TRUE(flipped.upside_down);
  EXPECT_STREQ(flipped.reason, "upside down");
  const PlacementOutcome flipped_pitch = judge_placement(n, at(0.0, 0.0, 3.14159265));
  EXPECT_EQ(flipped_pitch.score, 0.0);
  EXPECT_STREQ(flipped_pitch.reason, "upside down");
  for (const auto& [roll, pitch] : {std::pair{0.0873, 0.0}, std::pair{-0.0873, 0.0}, std::pair{0.0, 0.0873}, std::pair{0.0, -0.0873}}) {
    // 5 deg of roll or pitch, its centre on the seat's height.
    const PlacementOutcome tilted = judge_placement(n, at(1.0, roll, pitch));
    EXPECT_EQ(tilted.score, 0.0) << roll << " " << pitch;
    EXPECT_STREQ(tilted.reason, "tilted in roll or pitch further than the pocket takes");
    EXPECT_NEAR(tilted.tilt_rad, 0.0873, 1e-6);
  }
  const PlacementOutcome pushed = judge_placement(n, at(-5.0, 0.0, 0.0));
  EXPECT_EQ(pushed.score, 0.0);
  EXPECT_STREQ(pushed.reason, "pushed into the seat (a corner below it: over-inserted)");
  EXPECT_NEAR(pushed.lowest_corner_m, -0.005, 1e-9);
  // A small tilt within the pocket's tolerance still seats; so does a plate 1 mm below
  // (arm and finger compliance take it up).
  EXPECT_EQ(judge_placement(n, at(1.0, 0.01, 0.0)).score, 1.0);
  EXPECT_EQ(judge_placement(n, at(-1.0, 0.0, 0.0)).score, 1.0);
}

// The nest's plate sensor is a sensor, not the referee: it reads a plate lying flat on the
// seat, and nothing else.
TEST(NestSensor, ReadsSeatedOnlyForAPlateFlatOnTheSeat) {
  const NestPocket n = nest();
  const Eigen::Isometry3d flat = n.T_world_nest * Eigen::Translation3d(0, 0, 0.5 * kPlateHeightM);
  EXPECT_TRUE(nest_sensor_reads_seated(n, flat));
  EXPECT_TRUE(nest_sensor_reads_seated(n, flat * Eigen::Translation3d(0.0005, -0.0005, 0.0004)));
  EXPECT_FALSE(nest_sensor_reads_seated(n, flat * Eigen::Translation3d(0, 0, n.lip_m)));         // on the lip
  EXPECT_FALSE(nest_sensor_reads_seated(n, flat * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX())));  // tilted
  EXPECT_FALSE(nest_sensor_reads_seated(n, flat * Eigen::Translation3d(0.15, 0, 0)));             // beside the nest
  // What the judge leaves behind: seated for a 1, not seated for a 0.5 or a plate on the lip.
  const Eigen::Isometry3d release = n.T_world_nest * Eigen::Translation3d(0, 0, 0.5 * kPlateHeightM + 0.001);
  EXPECT_TRUE(nest_sensor_reads_seated(n, judge_placement(n, release).T_world_plate_final));
  const PlacementOutcome minor = judge_placement(n, release * Eigen::Translation3d(0.003, 0, 0));
  ASSERT_EQ(minor.score, 0.5);
  EXPECT_FALSE(nest_sensor_reads_seated(n, minor.T_world_plate_final));
  const PlacementOutcome lip = judge_placement(n, release * Eigen::Translation3d(0, 0.006, 0));
  ASSERT_EQ(lip.score, 0.0);
  EXPECT_FALSE(nest_sensor_reads_seated(n, lip.T_world_plate_final));
}

}  // namespace
}  // namespace platehand::drivers::sim
