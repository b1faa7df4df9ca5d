// The master control's decisions: assignment by estimated finish, reservations that keep
// two robots from one station, free sites, and lost robots (stranded and in-doubt plates).
#include "fsm/fleet/fleet_master.hpp"

#include <gtest/gtest.h>

namespace platehand::fsm::fleet {
namespace {

FleetConfig lab(std::vector<std::string> robots = {"r1", "r2"}) {
  FleetConfig c;
  c.stations = {{"storage", 8, 4}, {"pipetting", 1, 0}, {"sealer", 1, 0}, {"reader", 1, 0}, {"pipetting_b", 1, 0}};
  c.robots = std::move(robots);
  c.costs.default_drive_s = 30.0;
  c.costs.drive_s[{"storage", "pipetting"}] = 20.0;
  return c;
}

struct Fleet {
  FleetConfig config;
  FleetState state;
  std::vector<OrderToSend> sent;
  std::vector<std::string> notes;
  explicit Fleet(FleetConfig c) : config(std::move(c)), state(initial_fleet_state(config)) {}
  FleetOutputs feed(const FleetEvent& e) {
    auto r = step(state, e, config);
    state = r.state;
    sent.insert(sent.end(), r.outputs.orders.begin(), r.outputs.orders.end());
    notes.insert(notes.end(), r.outputs.notes.begin(), r.outputs.notes.end());
    return r.outputs;
  }
  // A platehand robot: its factsheet offers run, then its first state.
  void online(const std::string& robot, const std::string& station, double t = 0.0) {
    feed(RobotOffer{robot, t, true});
    feed(RobotReport{robot, t, "", StepProgress::kNotDone, StepProgress::kNotDone, std::nullopt, station, ""});
  }
  const TransferRecord& transfer(const std::string& id) const {
    for (const auto& t : state.transfers)
      if (t.request.id == id) return t;
    throw std::out_of_range(id);
  }
  const RobotRecord& robot(const std::string& id) const {
    for (const auto& r : state.robots)
      if (r.id == id) return r;
    throw std::out_of_range(id);
  }
  // The robot's report of its order: pick/drop progress and what it holds.
  void report(const std::string& robot, double t, StepProgress pick, StepProgress drop, std::optional<std::string> load,
              const std::string& station, const std::string& detail = "") {
    feed(RobotReport{robot, t, this->robot(robot).order_id, pick, drop, std::move(load), station, detail});
  }
};

TransferRequest move(std::string id, std::string plate, std::string from, std::string to) {
  return {std::move(id), std::move(plate), std::move(from), std::move(to), ""};
}

void expect_no_station_reserved_twice(const FleetState& s) {
  for (std::size_t i = 0; i < s.reservations.size(); ++i)
    for (std::size_t k = i + 1; k < s.reservations.size(); ++k)
      if (s.reservations[i].station == s.reservations[k].station) {
        EXPECT_EQ(s.reservations[i].robot, s.reservations[k].robot) << s.reservations[i].station << " reserved to two robots";
      }
}

TEST(FleetMaster, NoRobotIsAssignedBeforeItsFirstReport) {
  Fleet f(lab());
  const auto out = f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  EXPECT_TRUE(out.orders.empty());
  f.online("r2", "sealer", 1.0);
  ASSERT_EQ(f.sent.size(), 1u);
  EXPECT_EQ(f.sent[0].robot, "r2");
  EXPECT_EQ(f.sent[0].order_id, "t1.1");
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kAssigned);
}

TEST(FleetMaster, EachTransferGoesToTheRobotThatFinishesItFirst) {
  Fleet f(lab());
  f.online("r1", "reader");
  f.online("r2", "storage");  // at the source: no drive there
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  ASSERT_EQ(f.sent.size(), 1u);
  EXPECT_EQ(f.sent[0].robot, "r2");
  EXPECT_DOUBLE_EQ(estimate_s(f.config, f.robot("r1"), f.transfer("t1").request), 30.0 + 50.0 + 20.0 + 55.0);
}

TEST(FleetMaster, ATieGoesToTheLowerRobotId) {
  Fleet f(lab({"r2", "r1"}));
  f.online("r2", "sealer");
  f.online("r1", "sealer");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  ASSERT_EQ(f.sent.size(), 1u);
  EXPECT_EQ(f.sent[0].robot, "r1");
}

TEST(FleetMaster, TwoRobotsNeverShareAStation) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.online("r2", "storage");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting"), move("t2", "P2", "storage", "sealer")}, 0.0});
  ASSERT_EQ(f.sent.size(), 1u) << "storage is r1's until its pick there has ended";
  expect_no_station_reserved_twice(f.state);
  f.report("r1", 60.0, StepProgress::kFinished, StepProgress::kNotDone, "P1", "storage");
  EXPECT_EQ(f.sent.size(), 1u) << "r1's base still stands at storage's dock";
  f.report("r1", 61.0, StepProgress::kFinished, StepProgress::kRunning, "P1", "storage");
  ASSERT_EQ(f.sent.size(), 2u) << "r1's drop began with its drive away";
  EXPECT_EQ(f.sent[1].robot, "r2");
  EXPECT_EQ(f.sent[1].transfer, "t2");
  expect_no_station_reserved_twice(f.state);
  f.report("r1", 120.0, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "pipetting");
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kDone);
  EXPECT_EQ(f.state.occupied.at("pipetting"), 1);
  EXPECT_EQ(f.state.occupied.at("storage"), 3);
  EXPECT_TRUE(f.robot("r1").order_id.empty());
}

TEST(FleetMaster, ADestinationNeedsAFreeSite) {
  FleetConfig c = lab();
  c.stations[2].occupied = 1;  // the sealer holds a plate
  Fleet f(c);
  f.online("r1", "storage");
  f.online("r2", "reader");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "sealer"), move("t2", "P0", "sealer", "reader")}, 0.0});
  ASSERT_EQ(f.sent.size(), 1u);
  EXPECT_EQ(f.sent[0].transfer, "t2") << "t1 waits: the sealer's one site is taken";
  const std::string robot = f.sent[0].robot;
  f.report(robot, 50.0, StepProgress::kFinished, StepProgress::kNotDone, "P0", "sealer");
  ASSERT_EQ(f.sent.size(), 1u) << "the sealer is still reserved to the robot that just picked there";
  f.report(robot, 100.0, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "reader");
  ASSERT_EQ(f.sent.size(), 2u);
  EXPECT_EQ(f.sent[1].transfer, "t1");
}

TEST(FleetMaster, ALostRobotsPlateStaysItsAndTheQueueGoesToTheOthers) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.online("r2", "reader");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting"), move("t2", "P2", "storage", "sealer")}, 0.0});
  ASSERT_EQ(f.sent.size(), 1u);
  f.report("r1", 50.0, StepProgress::kFinished, StepProgress::kRunning, "P1", "storage");
  ASSERT_EQ(f.sent.size(), 2u);
  EXPECT_EQ(f.sent[1].robot, "r2");
  f.feed(RobotConnection{"r1", 60.0, false});  // its last will
  EXPECT_EQ(f.robot("r1").link, RobotLink::kLost);
  const TransferRecord& t1 = f.transfer("t1");
  EXPECT_EQ(t1.phase, TransferPhase::kStranded);
  EXPECT_EQ(t1.robot, "r1");
  EXPECT_NE(t1.detail.find("held by lost robot r1"), std::string::npos) << t1.detail;
  EXPECT_EQ(f.state.occupied.at("pipetting"), 0) << "never assumed delivered";
  f.feed(TransfersRequested{{move("t3", "P3", "storage", "reader")}, 61.0});
  f.report("r2", 110.0, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "sealer");
  ASSERT_EQ(f.sent.size(), 3u);
  EXPECT_EQ(f.sent[2].robot, "r2") << "r1 is out";
  f.report("r2", 200.0, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "reader");
  EXPECT_TRUE(all_transfers_ended(f.state));
  EXPECT_EQ(f.transfer("t3").phase, TransferPhase::kDone);
}

TEST(FleetMaster, ARobotLostBeforeItsPickLeavesTheTransferInDoubtUntilItReports) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.online("r2", "reader");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  f.feed(RobotConnection{"r1", 5.0, false});
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kInDoubt);
  EXPECT_FALSE(all_transfers_ended(f.state));
  f.feed(TransfersRequested{{move("t2", "P2", "storage", "sealer")}, 6.0});
  EXPECT_EQ(f.sent.size(), 1u) << "storage stays r1's: it may be there, picking";
  // r1 comes back restarted: no such order, nothing held. The pick never happened.
  f.feed(RobotReport{"r1", 30.0, "", StepProgress::kNotDone, StepProgress::kNotDone, std::nullopt, "storage", ""});
  EXPECT_EQ(f.robot("r1").link, RobotLink::kOnline);
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kAssigned);
  EXPECT_EQ(f.transfer("t1").attempts, 2);
  EXPECT_EQ(f.transfer("t1").order_id, "t1.2");
  expect_no_station_reserved_twice(f.state);
}

TEST(FleetMaster, ARobotBackReportingItsPickFailedEndsTheTransfer) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  f.feed(RobotConnection{"r1", 5.0, false});
  f.feed(RobotReport{"r1", 20.0, "t1.1", StepProgress::kFailed, StepProgress::kNotDone, std::nullopt, "storage", "no plate"});
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kFailed) << "not sent again: its report says the pick failed";
  EXPECT_TRUE(f.state.reservations.empty());
}

TEST(FleetMaster, ARobotBackWithItsOrderGoesOn) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  f.feed(RobotConnection{"r1", 5.0, false});
  f.feed(RobotReport{"r1", 20.0, "t1.1", StepProgress::kFinished, StepProgress::kNotDone, "P1", "storage", ""});
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kPicked);
  EXPECT_EQ(f.sent.size(), 1u) << "no second order for it";
  f.feed(RobotReport{"r1", 80.0, "t1.1", StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "pipetting", ""});
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kDone);
}

TEST(FleetMaster, AStrandedPlateIsDeliveredWhenItsRobotComesBackAndFinishes) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  f.report("r1", 50.0, StepProgress::kFinished, StepProgress::kNotDone, "P1", "storage");
  f.feed(RobotConnection{"r1", 55.0, false});
  ASSERT_EQ(f.transfer("t1").phase, TransferPhase::kStranded);
  f.feed(RobotReport{"r1", 70.0, "t1.1", StepProgress::kFinished, StepProgress::kNotDone, "P1", "storage", ""});
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kPicked);
  f.feed(RobotReport{"r1", 90.0, "t1.1", StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "pipetting", ""});
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kDone);
}

TEST(FleetMaster, ARobotWhoseStateStopsIsTakenOut) {
  Fleet f(lab());
  f.online("r1", "storage", 0.0);
  f.online("r2", "reader", 0.0);
  f.feed(Tick{60.0});
  EXPECT_EQ(f.robot("r1").link, RobotLink::kOnline);
  f.online("r2", "reader", 60.0);
  f.feed(Tick{70.0});
  EXPECT_EQ(f.robot("r1").link, RobotLink::kLost);
  EXPECT_NE(f.robot("r1").lost_because.find("no state for 70 s"), std::string::npos) << f.robot("r1").lost_because;
  EXPECT_EQ(f.robot("r2").link, RobotLink::kOnline);
}

TEST(FleetMaster, AFailedPickEndsTheTransferAndIsNotRetried) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  f.report("r1", 40.0, StepProgress::kFailed, StepProgress::kNotDone, std::nullopt, "storage", "no plate found");
  const TransferRecord& t = f.transfer("t1");
  EXPECT_EQ(t.phase, TransferPhase::kFailed);
  EXPECT_NE(t.detail.find("pick failed: no plate found"), std::string::npos) << t.detail;
  EXPECT_TRUE(f.state.reservations.empty());
  EXPECT_TRUE(f.robot("r1").order_id.empty());
  EXPECT_EQ(f.sent.size(), 1u);
}

TEST(FleetMaster, AFailedDropSaysWhoHoldsThePlate) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting")}, 0.0});
  f.report("r1", 40.0, StepProgress::kFinished, StepProgress::kNotDone, "P1", "storage");
  f.report("r1", 90.0, StepProgress::kFinished, StepProgress::kFailed, "P1", "pipetting", "seat blocked");
  EXPECT_NE(f.transfer("t1").detail.find("P1 is held by r1"), std::string::npos) << f.transfer("t1").detail;
  f.feed(TransfersRequested{{move("t2", "P2", "storage", "sealer")}, 91.0});
  EXPECT_EQ(f.sent.size(), 1u) << "a robot holding a plate takes no transfer";
}

TEST(FleetMaster, APlatesNextHopWaitsForItsPreviousAndFailsWithIt) {
  Fleet f(lab());
  f.online("r1", "storage");
  f.online("r2", "storage");
  TransferRequest hop2 = move("t2", "P1", "pipetting", "sealer");
  hop2.after = "t1";
  TransferRequest other = move("t3", "P2", "storage", "reader");
  TransferRequest other2 = move("t4", "P2", "reader", "sealer");
  other2.after = "t3";
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting"), hop2, other, other2}, 0.0});
  ASSERT_EQ(f.sent.size(), 1u);
  EXPECT_EQ(f.sent[0].transfer, "t1") << "t2 waits for t1; t3 for storage";
  f.report(f.sent[0].robot, 20.0, StepProgress::kFinished, StepProgress::kRunning, "P1", "storage");
  ASSERT_EQ(f.sent.size(), 2u);
  EXPECT_EQ(f.sent[1].transfer, "t3");
  f.report(f.sent[0].robot, 40.0, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "pipetting");
  ASSERT_EQ(f.sent.size(), 3u);
  EXPECT_EQ(f.sent[2].transfer, "t2");
  f.report(f.sent[1].robot, 50.0, StepProgress::kFailed, StepProgress::kNotDone, std::nullopt, "storage", "no plate");
  EXPECT_EQ(f.transfer("t4").phase, TransferPhase::kFailed);
  EXPECT_NE(f.transfer("t4").detail.find("t3 before it is failed"), std::string::npos) << f.transfer("t4").detail;
}

TEST(FleetMaster, BadRequestsAreRefusedByName) {
  Fleet f(lab());
  const auto refused = [&](TransferRequest t) {
    try {
      f.feed(TransfersRequested{{std::move(t)}, 0.0});
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(refused(move("t1", "P1", "centrifuge", "sealer")), "transfer 't1': from 'centrifuge' is no station");
  EXPECT_EQ(refused(move("t1", "P1", "sealer", "sealer")), "transfer 't1': from and to are the same station");
  EXPECT_EQ(refused(move("t1", "", "storage", "sealer")), "transfer 't1': plate is empty");
  f.feed(TransfersRequested{{move("t1", "P1", "storage", "sealer")}, 0.0});
  EXPECT_EQ(refused(move("t1", "P2", "storage", "reader")), "transfer 't1': the id is used already");
  TransferRequest after = move("t2", "P1", "sealer", "reader");
  after.after = "t0";
  EXPECT_EQ(refused(after), "transfer 't2': after 't0' is no transfer requested before it");
  after.after = "t1";
  after.from = "reader";
  after.to = "pipetting";
  EXPECT_EQ(refused(after), "transfer 't2': after 't1', which does not bring P1 to reader");
  FleetConfig twice = lab({"r1", "r1"});
  EXPECT_THROW((void)initial_fleet_state(twice), std::invalid_argument);
}

TEST(FleetMaster, TheSameEventsGiveTheSameDecisions) {
  const auto run = [] {
    Fleet f(lab());
    f.online("r1", "storage");
    f.online("r2", "storage");
    f.feed(TransfersRequested{{move("t1", "P1", "storage", "pipetting"), move("t2", "P2", "storage", "sealer"),
                               move("t3", "P3", "storage", "reader")}, 0.0});
    f.report("r1", 50.0, StepProgress::kFinished, StepProgress::kNotDone, "P1", "storage");
    f.feed(RobotConnection{"r1", 60.0, false});
    f.report("r2", 100.0, StepProgress::kFinished, StepProgress::kNotDone, "P2", "storage");
    std::string trace;
    for (const auto& n : f.notes) trace += n + "\n";
    return trace;
  };
  EXPECT_EQ(run(), run());
  EXPECT_FALSE(run().empty());
}

}  // namespace
}  // namespace platehand::fsm::fleet

namespace platehand::fsm::fleet {
namespace {

// A hop to a processor carries its run: the order says so, the cost counts the run's time,
// and the transfer (and so the plate's next hop) ends only when the run has ended well. A
// failed run fails the transfer with the plate at the destination, not in the robot.
TEST(FleetMaster, AHopToAProcessorIsDoneWhenItsRunHasEndedWell) {
  FleetConfig c = lab({"r1"});
  c.costs.run_s["sealer"] = 40.0;
  Fleet f(c);
  f.online("r1", "storage");
  TransferRequest t1 = move("t1", "P1", "storage", "sealer"), t2 = move("t2", "P1", "sealer", "reader");
  t1.run_at_destination = true;
  t2.after = "t1";
  const RobotRecord& r1 = f.robot("r1");
  EXPECT_DOUBLE_EQ(estimate_s(c, r1, t1), estimate_s(c, r1, move("x", "P1", "storage", "sealer")) + 40.0);
  f.feed(TransfersRequested{{t1, t2}, 0.0});
  ASSERT_EQ(f.sent.size(), 1u);
  EXPECT_TRUE(f.sent[0].run);
  f.report("r1", 10, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "sealer");
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kPicked) << "dropped, not yet run";
  EXPECT_EQ(f.sent.size(), 1u) << "the next hop waits for the run";
  RobotReport ran{"r1", 50, f.robot("r1").order_id, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "sealer", ""};
  ran.run = StepProgress::kFinished;
  f.feed(ran);
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kDone);
  ASSERT_EQ(f.sent.size(), 2u);
  EXPECT_EQ(f.sent[1].transfer, "t2");
  EXPECT_FALSE(f.sent[1].run);

  // A second plate whose run fails: failed, at the sealer, and its next hop fails with it.
  Fleet g(c);
  g.online("r1", "storage");
  TransferRequest u1 = move("u1", "P2", "storage", "sealer"), u2 = move("u2", "P2", "sealer", "reader");
  u1.run_at_destination = true;
  u2.after = "u1";
  g.feed(TransfersRequested{{u1, u2}, 0.0});
  RobotReport failed{"r1", 30, g.robot("r1").order_id, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "sealer",
                     "instrument sealer ended its run FAULT"};
  failed.run = StepProgress::kFailed;
  g.feed(failed);
  EXPECT_EQ(g.transfer("u1").phase, TransferPhase::kFailed);
  EXPECT_NE(g.transfer("u1").detail.find("run failed"), std::string::npos) << g.transfer("u1").detail;
  EXPECT_NE(g.transfer("u1").detail.find("P2 is at sealer"), std::string::npos) << g.transfer("u1").detail;
  EXPECT_EQ(g.state.occupied["sealer"], 1);
  EXPECT_EQ(g.transfer("u2").phase, TransferPhase::kFailed);
  EXPECT_TRUE(g.state.reservations.empty());
}

}  // namespace
}  // namespace platehand::fsm::fleet

namespace platehand::fsm::fleet {
namespace {

// Any compliant robot that offers pick and drop takes part: one whose factsheet offers no
// run only moves the plate (the decision says the run is not started, the transfer is done
// at the drop); one that sends no factsheet waits offer_wait_s, then is taken the same way.
TEST(FleetMaster, ARobotThatOffersNoRunOnlyMovesThePlate) {
  FleetConfig c = lab({"foreign"});
  c.offer_wait_s = 5.0;
  TransferRequest t1 = move("t1", "P1", "storage", "sealer");
  t1.run_at_destination = true;

  Fleet f(c);
  f.feed(TransfersRequested{{t1}, 0.0});
  f.feed(RobotOffer{"foreign", 0.5, false});
  f.feed(RobotReport{"foreign", 1.0, "", StepProgress::kNotDone, StepProgress::kNotDone, std::nullopt, "storage", ""});
  ASSERT_EQ(f.sent.size(), 1u);
  EXPECT_FALSE(f.sent[0].run);
  EXPECT_FALSE(f.transfer("t1").run_ordered);
  bool said = false;
  for (const auto& n : f.notes) said |= n.find("offers no run action: sealer's run is not started") != std::string::npos;
  EXPECT_TRUE(said);
  f.report("foreign", 9, StepProgress::kFinished, StepProgress::kFinished, std::nullopt, "sealer");
  EXPECT_EQ(f.transfer("t1").phase, TransferPhase::kDone) << "done at the drop: no run was ordered";

  Fleet g(c);
  g.feed(TransfersRequested{{t1}, 0.0});
  g.feed(RobotReport{"foreign", 1.0, "", StepProgress::kNotDone, StepProgress::kNotDone, std::nullopt, "storage", ""});
  EXPECT_TRUE(g.sent.empty()) << "its factsheet may still come";
  g.feed(Tick{5.5});
  EXPECT_TRUE(g.sent.empty()) << "4.5 s since its first report";
  g.feed(Tick{6.0});
  ASSERT_EQ(g.sent.size(), 1u);
  EXPECT_FALSE(g.sent[0].run);
  EXPECT_EQ(g.robot("foreign").offers_run, std::optional<bool>(false));
}

}  // namespace
}  // namespace platehand::fsm::fleet
