// The batch scheduler: a worked example whose optimum is known, property tests over
// random labs and batches (no deadlock, no site over its capacity, every route in order,
// never below the lower bound), an exact optimum on small batches, and the default lab.
#include <algorithm>
#include <cstdio>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "config/lab_config.hpp"
#include "fsm/scheduler/action_times.hpp"
#include "fsm/scheduler/lab_from_config.hpp"
#include "fsm/scheduler/schedule.hpp"
#include "fsm/scheduler/scheduler.hpp"

namespace platehand::fsm::scheduler {
namespace {

// "<prefix><n><suffix>" (GCC 12 warns wrongly on chained std::string additions, -Wrestrict).
std::string label(const char* prefix, int n, const char* suffix = "") {
  char text[96];
  std::snprintf(text, sizeof(text), "%s%d%s", prefix, n, suffix);
  return text;
}

// Storage S (slots), processors, discard D; every drive `travel` s; visits cost only the
// dock; pick and place 1 s each.
LabModel simple_lab(const std::vector<double>& runs, int slots, double travel, double dock = 0.0) {
  LabModel lab;
  lab.sites.push_back({"S", SiteKind::kStorage, slots, 0.0});
  for (std::size_t i = 0; i < runs.size(); ++i) lab.sites.push_back({label("X", static_cast<int>(i)), SiteKind::kProcessor, 1, runs[i]});
  lab.sites.push_back({"D", SiteKind::kDiscard, slots, 0.0});
  const std::size_t n = lab.sites.size();
  lab.travel_s.assign(n, std::vector<double>(n, travel));
  for (std::size_t i = 0; i < n; ++i) lab.travel_s[i][i] = 0.0;
  lab.times = ActionTimes{dock, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0};  // the travel table holds the drives
  return lab;
}

Batch copies(int count, const std::vector<SiteIndex>& route) {
  Batch b;
  for (int i = 0; i < count; ++i) b.plates.push_back({label("P", i + 1), route});
  return b;
}

// Replays a schedule and checks what must hold whatever the policy.
void expect_valid(const LabModel& lab, const Batch& batch, const ScheduleResult& r, const std::string& what) {
  ASSERT_EQ(r.stop, DecisionKind::kDone) << what << ": did not finish";
  std::vector<int> occupancy(lab.sites.size(), 0), stage(batch.plates.size(), 0);
  std::vector<double> ready(batch.plates.size(), 0.0);
  for (const PlateSpec& p : batch.plates) ++occupancy[static_cast<std::size_t>(p.route.front())];
  double robot_free = 0.0;
  for (const Transfer& t : r.transfers) {
    const auto p = static_cast<std::size_t>(t.plate);
    const auto& route = batch.plates[p].route;
    ASSERT_LT(stage[p] + 1, static_cast<int>(route.size())) << what;
    EXPECT_EQ(t.from, route[static_cast<std::size_t>(stage[p])]) << what << ": plate " << batch.plates[p].id << " out of its route";
    EXPECT_EQ(t.to, route[static_cast<std::size_t>(stage[p] + 1)]) << what << ": plate " << batch.plates[p].id << " out of its route";
    EXPECT_GE(t.start_s, robot_free - 1e-9) << what << ": the robot did two things at once";
    EXPECT_GE(t.pick_start_s, ready[p] - 1e-9) << what << ": picked before its run ended";
    --occupancy[static_cast<std::size_t>(t.from)];
    ++occupancy[static_cast<std::size_t>(t.to)];
    EXPECT_LE(occupancy[static_cast<std::size_t>(t.to)], lab.sites[static_cast<std::size_t>(t.to)].capacity)
        << what << ": two plates in one site (" << lab.sites[static_cast<std::size_t>(t.to)].name << ")";
    ready[p] = t.end_s + lab.sites[static_cast<std::size_t>(t.to)].run_s;
    ++stage[p];
    robot_free = t.end_s;
  }
  for (std::size_t p = 0; p < batch.plates.size(); ++p)
    EXPECT_EQ(stage[p] + 1, static_cast<int>(batch.plates[p].route.size())) << what << ": plate " << batch.plates[p].id << " unfinished";
  const LowerBound bound = lower_bound(lab, batch);
  EXPECT_GE(r.makespan_s, bound.makespan_s - 1e-6) << what << ": below the lower bound (" << bound.binding << ")";
}

// The exact optimum over every order of transfers (branch and bound; small batches only).
struct Exact {
  const LabModel& lab;
  const Batch& batch;
  double best = std::numeric_limits<double>::infinity();
  long nodes = 0;
  double remaining_robot(const LabState& s) const {
    double t = 0;
    for (std::size_t p = 0; p < batch.plates.size(); ++p) {
      const auto& route = batch.plates[p].route;
      for (std::size_t k = static_cast<std::size_t>(s.plates[p].stage) + 1; k < route.size(); ++k)
        t += lab.pick_total_s() + lab.travel_s[static_cast<std::size_t>(route[k - 1])][static_cast<std::size_t>(route[k])] +
             lab.visit_s(true) + lab.place_total_s();
    }
    return t;
  }
  void search(const LabState& s) {
    ++nodes;
    if (all_done(batch, s)) {
      best = std::min(best, s.now_s);
      return;
    }
    if (s.now_s + remaining_robot(s) >= best - 1e-9) return;
    for (PlateIndex p = 0; p < batch.plate_count(); ++p) {
      if (plate_done(batch, s, p)) continue;
      const auto to = static_cast<std::size_t>(batch.plates[static_cast<std::size_t>(p)].route[static_cast<std::size_t>(s.plates[static_cast<std::size_t>(p)].stage + 1)]);
      if (s.occupancy[to] >= lab.sites[to].capacity) continue;
      LabState next = s;
      apply(lab, batch, plan_transfer(lab, batch, s, p), next);
      search(next);
    }
  }
};

TEST(Scheduler, WorkedExampleMeetsItsKnownOptimumAndTheBound) {
  // One 100 s processor, no drives: plate 1 in (2 s), its run, out to D with plate 2
  // fetched and placed (4 s), plate 2's run, out (2 s): 2 + 100 + 4 + 100 + 2 = 208 s.
  const LabModel lab = simple_lab({100.0}, 4, 0.0);
  const Batch batch = copies(2, {0, 1, 2});
  const ScheduleResult r = run_schedule(lab, batch, Policy::kDispatch);
  expect_valid(lab, batch, r, "worked example");
  EXPECT_DOUBLE_EQ(r.makespan_s, 208.0);
  const LowerBound b = lower_bound(lab, batch);
  EXPECT_DOUBLE_EQ(b.makespan_s, 208.0);
  EXPECT_EQ(b.binding, "site X0");
  Exact exact{lab, batch};
  exact.search(initial_state(lab, batch));
  EXPECT_DOUBLE_EQ(exact.best, 208.0);
  // Sequential does the same here: one processor, nothing to overlap but the turnaround.
  EXPECT_DOUBLE_EQ(run_schedule(lab, batch, Policy::kSequential).makespan_s, 208.0);
}

TEST(Scheduler, TwoProcessorsOverlapWhereSequentialWaits) {
  // S -> X0 (100 s) -> X1 (100 s) -> D, 10 s drives: the second plate runs on X0 while the
  // first runs on X1.
  const LabModel lab = simple_lab({100.0, 100.0}, 4, 10.0);
  const Batch batch = copies(3, {0, 1, 2, 3});
  const ScheduleResult dispatch = run_schedule(lab, batch, Policy::kDispatch);
  const ScheduleResult sequential = run_schedule(lab, batch, Policy::kSequential);
  expect_valid(lab, batch, dispatch, "dispatch");
  expect_valid(lab, batch, sequential, "sequential");
  EXPECT_LT(dispatch.makespan_s, 0.75 * sequential.makespan_s);
}

TEST(Scheduler, CrossingRoutesNeverDeadlock) {
  // A goes X0 then X1, B goes X1 then X0: with A in X0 and B in X1 neither could move.
  LabModel lab = simple_lab({50.0, 50.0}, 8, 5.0);
  Batch batch;
  for (int i = 0; i < 3; ++i) {
    batch.plates.push_back({label("A", i), {0, 1, 2, 3}});
    batch.plates.push_back({label("B", i), {0, 2, 1, 3}});
  }
  const LabState start = initial_state(lab, batch);
  LabState deadlocked = start;
  apply(lab, batch, plan_transfer(lab, batch, deadlocked, 0), deadlocked);  // A0 into X0
  apply(lab, batch, plan_transfer(lab, batch, deadlocked, 1), deadlocked);  // B0 into X1
  EXPECT_FALSE(is_completable(lab, batch, deadlocked));
  EXPECT_EQ(next_transfer(lab, batch, deadlocked).kind, DecisionKind::kBlocked);
  LabState a_in = start;
  apply(lab, batch, plan_transfer(lab, batch, a_in, 0), a_in);
  const Decision d = next_transfer(lab, batch, a_in);
  ASSERT_EQ(d.kind, DecisionKind::kTransfer);
  EXPECT_FALSE(d.transfer.plate == 1 && d.transfer.to == 2) << "B into X1 while A holds X0 is the deadlock";
  for (const Policy policy : {Policy::kDispatch, Policy::kSequential})
    expect_valid(lab, batch, run_schedule(lab, batch, policy), to_string(policy));
}

TEST(Scheduler, TheSameStateGivesTheSameSchedule) {
  const LabModel lab = simple_lab({30.0, 70.0, 20.0}, 8, 7.0, 3.0);
  const Batch batch = copies(6, {0, 1, 2, 3, 4});
  const ScheduleResult a = run_schedule(lab, batch, Policy::kDispatch), b = run_schedule(lab, batch, Policy::kDispatch);
  ASSERT_EQ(a.transfers.size(), b.transfers.size());
  for (std::size_t k = 0; k < a.transfers.size(); ++k) {
    EXPECT_EQ(a.transfers[k].plate, b.transfers[k].plate);
    EXPECT_EQ(a.transfers[k].end_s, b.transfers[k].end_s);
  }
}

TEST(Scheduler, BadLabsAndBatchesAreRefusedByName) {
  const LabModel lab = simple_lab({10.0}, 2, 1.0);
  auto message = [&](const Batch& b) {
    try {
      validate(lab, b);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(copies(3, {0, 1, 2})).find("site 'S': 3 plates start there, it has 2"), std::string::npos);
  EXPECT_NE(message({{{"P1", {0}}}}).find("plate 'P1'"), std::string::npos);
  EXPECT_NE(message({{{"P1", {0, 7}}}}).find("route step 1 is not a site"), std::string::npos);
  EXPECT_NE(message({{{"P1", {0, 1, 1, 2}}}}).find("stays at 'X0'"), std::string::npos);
  EXPECT_NE(message({{{"P1", {0, 2}}, {"P1", {0, 2}}}}).find("given twice"), std::string::npos);
  LabModel bad = lab;
  bad.times.pick_s = -1;
  EXPECT_THROW(validate(bad, copies(1, {0, 1, 2})), std::invalid_argument);
  bad = lab;
  bad.travel_s.pop_back();
  EXPECT_THROW(validate(bad, copies(1, {0, 1, 2})), std::invalid_argument);
}

// Random labs (2 to 5 processors, random runs, drives and slots) and batches (1 to 8
// plates, each through a random order of a random subset of the processors).
struct RandomCase {
  LabModel lab;
  Batch batch;
};
RandomCase random_case(std::mt19937_64& rng, int max_plates) {
  std::uniform_int_distribution<int> processors(2, 5), plates(1, max_plates);
  std::uniform_real_distribution<double> run(0.0, 300.0), drive(0.0, 40.0);
  RandomCase c;
  std::vector<double> runs(static_cast<std::size_t>(processors(rng)));
  for (double& r : runs) r = run(rng);
  const int n = plates(rng);
  c.lab = simple_lab(runs, n + std::uniform_int_distribution<int>(0, 3)(rng), 0.0, 4.0);
  for (auto& row : c.lab.travel_s)
    for (double& t : row) t = 0.0;
  const std::size_t sites = c.lab.sites.size();
  for (std::size_t a = 0; a < sites; ++a)
    for (std::size_t b = a + 1; b < sites; ++b) c.lab.travel_s[a][b] = c.lab.travel_s[b][a] = drive(rng);
  c.lab.localize = rng() % 2 ? LocalizeMode::kOnChange : LocalizeMode::kEveryVisit;
  c.lab.times.touch_s = 20.0;
  for (int i = 0; i < n; ++i) {
    std::vector<SiteIndex> middle;
    for (std::size_t k = 0; k < runs.size(); ++k)
      if (rng() % 3 != 0) middle.push_back(static_cast<SiteIndex>(k + 1));
    std::shuffle(middle.begin(), middle.end(), rng);
    std::vector<SiteIndex> route = {0};
    route.insert(route.end(), middle.begin(), middle.end());
    route.push_back(static_cast<SiteIndex>(sites - 1));
    c.batch.plates.push_back({label("R", i), route});
  }
  return c;
}

TEST(SchedulerProperties, RandomLabsAndBatchesFinishInOrderWithinCapacityAndAboveTheBound) {
  std::mt19937_64 rng(20261222);
  for (int k = 0; k < 300; ++k) {
    const RandomCase c = random_case(rng, 8);
    for (const Policy policy : {Policy::kDispatch, Policy::kSequential}) {
      const ScheduleResult r = run_schedule(c.lab, c.batch, policy);
      expect_valid(c.lab, c.batch, r, label("case ", k, policy == Policy::kDispatch ? " dispatch" : " sequential"));
      if (HasFailure()) return;
    }
  }
}

TEST(SchedulerProperties, SmallBatchesAgainstTheExactOptimum) {
  std::mt19937_64 rng(7);
  double worst = 1.0, sum = 0.0;
  int cases = 0;
  for (int k = 0; k < 60; ++k) {
    const RandomCase c = random_case(rng, 4);
    const ScheduleResult r = run_schedule(c.lab, c.batch, Policy::kDispatch);
    Exact exact{c.lab, c.batch};
    exact.best = r.makespan_s + 1e-6;  // the scheduler's answer bounds the search
    exact.search(initial_state(c.lab, c.batch));
    const double optimum = std::min(exact.best, r.makespan_s);
    ASSERT_GE(optimum, lower_bound(c.lab, c.batch).makespan_s - 1e-6) << "case " << k << ": the bound is no bound";
    const double gap = r.makespan_s / optimum;
    worst = std::max(worst, gap);
    sum += gap;
    ++cases;
  }
  std::printf("dispatch / exact optimum over %d batches of 1-4 plates: mean %.4f, worst %.4f\n", cases, sum / cases, worst);
  EXPECT_LT(worst, 1.2);
}

TEST(SchedulerOnTheDefaultLab, EightCmcPlatesNearTheBoundAndFasterThanSequential) {
  const config::LabConfig lab = config::default_lab_config();
  for (const LocalizeMode mode : {LocalizeMode::kOnChange, LocalizeMode::kEveryVisit}) {
    const LabModel model = lab_model(lab, ActionTimes{}, mode);
    const Batch batch = protocol_batch(lab, model, 8);
    const ScheduleResult dispatch = run_schedule(model, batch, Policy::kDispatch);
    const ScheduleResult sequential = run_schedule(model, batch, Policy::kSequential);
    expect_valid(model, batch, dispatch, "dispatch");
    expect_valid(model, batch, sequential, "sequential");
    const LowerBound bound = lower_bound(model, batch);
    std::printf("default lab, 8 plates, %s: dispatch %.0f s, sequential %.0f s, bound %.0f s (%s): ratio %.3f, "
                "%.2fx sequential (the bound allows %.2fx)\n",
                to_string(mode), dispatch.makespan_s, sequential.makespan_s, bound.makespan_s, bound.binding.c_str(),
                dispatch.makespan_s / bound.makespan_s, sequential.makespan_s / dispatch.makespan_s,
                sequential.makespan_s / bound.makespan_s);
    EXPECT_EQ(bound.binding, "site pipetting_station") << "the study's bottleneck";
    EXPECT_LE(dispatch.makespan_s, 1.15 * bound.makespan_s);
    // Touching at every visit lengthens the pipetting station's turnaround, so less of
    // the sequential time can be overlapped (the bound itself allows 1.51x there).
    EXPECT_GE(sequential.makespan_s / dispatch.makespan_s, mode == LocalizeMode::kOnChange ? 1.5 : 1.4);
  }
}

TEST(SchedulerOnTheDefaultLab, TheProtocolIsTheCmcRoute) {
  const config::LabConfig lab = config::default_lab_config();
  const LabModel model = lab_model(lab, ActionTimes{}, LocalizeMode::kOnChange);
  std::vector<std::string> names;
  for (const SiteIndex s : protocol_route(lab, model)) names.push_back(model.sites[static_cast<std::size_t>(s)].name);
  EXPECT_EQ(names, (std::vector<std::string>{"storage", "pipetting_station", "plate_sealer", "plate_reader", "discard"}));
  EXPECT_EQ(model.sites[static_cast<std::size_t>(model.site("pipetting_station"))].run_s, 420.0);
  EXPECT_EQ(model.sites[static_cast<std::size_t>(model.site("storage"))].capacity, 12);
  EXPECT_EQ(model.start_site, model.site("storage"));
}

TEST(ActionTimeEstimator, MeansOfTheMeasuredPhasesWithThePriorAsOneSample) {
  const LabModel lab = simple_lab({100.0}, 4, 10.0);  // S, X0, D; 10 s drives
  ActionTimes prior;
  prior.touch_s = 30.0;
  prior.pick_s = 10.0;
  prior.drive_overhead_s = 0.0;
  ActionTimeEstimator e(prior);
  executor::StepRecord pick_s{}, place_x{}, pick_x{}, failed{};
  pick_s.ok = true, pick_s.action = config::StepAction::kPick, pick_s.station = "S";
  pick_s.phases = {{"Navigate", 1.0}, {"DockVL", 8.0}, {"LocalizeMarker", 4.0}, {"Touch", 25.0}, {"SolvePose", 1.0}, {"PickPlate", 6.0}};
  place_x.ok = true, place_x.action = config::StepAction::kPlace, place_x.station = "X0";
  place_x.phases = {{"Navigate", 14.0}, {"Touch", 28.0}, {"PlacePlate", 12.0}};
  pick_x.ok = true, pick_x.action = config::StepAction::kPick, pick_x.station = "X0";  // a reused pose: no touch
  pick_x.phases = {{"Navigate", 5.0}, {"LocalizeMarker", 4.0}, {"PickPlate", 8.0}};
  failed.ok = false, failed.action = config::StepAction::kPick, failed.station = "X0";
  failed.phases = {{"PickPlate", 100.0}};
  e.observe_run(lab, {pick_s, place_x, pick_x, failed});
  EXPECT_EQ(e.visits(), 3);
  const ActionTimes t = e.estimate();
  EXPECT_DOUBLE_EQ(t.touch_s, (30.0 + 26.0 + 28.0) / 3) << "touch and solve together, the prior once, no reused visit";
  EXPECT_DOUBLE_EQ(t.pick_s, (10.0 + 6.0 + 8.0) / 3) << "the failed step is left out";
  EXPECT_DOUBLE_EQ(t.drive_overhead_s, (0.0 + 4.0) / 2) << "14 s for a 10 s drive";
  EXPECT_DOUBLE_EQ(t.redock_drive_s, (prior.redock_drive_s + 5.0) / 2) << "a drive to where the base is";
  EXPECT_DOUBLE_EQ(t.dock_s, (prior.dock_s + 8.0) / 2);
}

}  // namespace
}  // namespace platehand::fsm::scheduler
