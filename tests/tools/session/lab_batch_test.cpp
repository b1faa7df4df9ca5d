// Batches of plates on the simulated robot: the scheduler's transfers carried out, every
// placement judged per plate, custody per plate, the same seed the same schedule.
#include <regex>

#include <gtest/gtest.h>

#include "config/batch_config.hpp"
#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "tools/session/lab_session.hpp"

namespace platehand::app {
namespace {

using fsm::batch::BatchRecord;
using fsm::scheduler::Policy;

const config::RobotConfig robot = config::default_robot_config();
const config::LabConfig lab = config::default_lab_config();

// The trace without the planner's wall-clock times.
std::vector<std::string> loop_time_trace(const std::vector<std::string>& trace) {
  static const std::regex wall_ms(", [0-9.]+ ms");
  std::vector<std::string> out;
  for (const std::string& line : trace) out.push_back(std::regex_replace(line, wall_ms, ""));
  return out;
}

int placements_at_one(const BatchRecord& b) {
  int n = 0;
  for (const auto& s : b.steps) {
    if (s.action != config::StepAction::kPlace) continue;
    EXPECT_EQ(s.score, 1.0) << s.plate << " " << s.station << ": " << s.judgement;
    n += s.score == 1.0 ? 1 : 0;
  }
  return n;
}

TEST(LabBatch, TwoPlatesShareTheLabAndTheSameSeedGivesTheSameSchedule) {
  const config::BatchConfig batch = config::protocol_batch_config(lab, 2);
  std::vector<std::string> first_trace;
  std::vector<std::string> first_order;
  for (int attempt = 0; attempt < 2; ++attempt) {
    LabSession s(robot, lab, 1, fsm::Strategy::kCvTf);
    const BatchRecord b = s.run_batch(batch, Policy::kDispatch);
    ASSERT_TRUE(b.completed) << b.failure;
    EXPECT_EQ(placements_at_one(b), 8);
    for (const auto& p : b.plates) {
      EXPECT_TRUE(p.done) << p.id;
      EXPECT_EQ(p.at, "discard") << p.id;
    }
    // Custody and the world's truth agree, plate by plate, slot by slot.
    EXPECT_EQ(s.world().plate_location("P001").text(), "discard[0]");
    EXPECT_EQ(s.world().plate_location("P002").text(), "discard[1]");
    const auto placed = s.world().placements();
    std::vector<std::string> placed_ids, step_ids;
    for (const auto& p : placed) placed_ids.push_back(p.plate);
    for (const auto& st : b.steps)
      if (st.action == config::StepAction::kPlace) step_ids.push_back(st.plate);
    EXPECT_EQ(placed_ids, step_ids);
    // The second plate left storage before the first reached the discard: the instruments overlapped.
    ASSERT_EQ(b.transfers.size(), 8u);
    double p1_done = 0, p2_start = 1e18;
    for (const auto& t : b.transfers) {
      if (t.plate == 0) p1_done = std::max(p1_done, t.end_s);
      if (t.plate == 1) p2_start = std::min(p2_start, t.start_s);
    }
    EXPECT_LT(p2_start, p1_done);
    std::vector<std::string> order;
    for (const auto& t : b.transfers) order.push_back(b.plates[static_cast<std::size_t>(t.plate)].id + " " + t.from + ">" + t.to);
    if (attempt == 0) {
      first_trace = loop_time_trace(s.trace());
      first_order = order;
    } else {
      EXPECT_EQ(order, first_order);
      EXPECT_EQ(loop_time_trace(s.trace()), first_trace);
    }
  }
}

TEST(LabBatch, PlatesFollowTheirOwnWorkflowsAndSlots) {
  const config::BatchConfig batch = config::load_batch_config_text(
      "plates:\n  - {id: READ-ONLY, slot: 5, workflow: [storage, plate_reader, discard]}\n  - {id: SEAL-ONLY, workflow: [storage, plate_sealer, discard]}\n",
      "batch.yaml", lab);
  LabSession s(robot, lab, 2, fsm::Strategy::kCvTf);
  const BatchRecord b = s.run_batch(batch, Policy::kDispatch);
  ASSERT_TRUE(b.completed) << b.failure;
  EXPECT_EQ(placements_at_one(b), 4);
  for (const auto& st : b.steps) {
    const std::string visited = st.plate + " " + st.station;
    EXPECT_TRUE(visited == "READ-ONLY storage" || visited == "READ-ONLY plate_reader" || visited == "READ-ONLY discard" ||
                visited == "SEAL-ONLY storage" || visited == "SEAL-ONLY plate_sealer" || visited == "SEAL-ONLY discard")
        << visited;
    if (visited == "READ-ONLY storage") {
      EXPECT_EQ(st.position, 5);  // picked from the slot the file named
    }
  }
}

TEST(LabBatch, SequentialRunsOnePlateToItsEndBeforeTheNext) {
  LabSession s(robot, lab, 1, fsm::Strategy::kCvTf);
  const BatchRecord b = s.run_batch(config::protocol_batch_config(lab, 2), Policy::kSequential);
  ASSERT_TRUE(b.completed) << b.failure;
  ASSERT_EQ(b.transfers.size(), 8u);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(b.transfers[i].plate, 0);
  for (std::size_t i = 4; i < 8; ++i) EXPECT_EQ(b.transfers[i].plate, 1);
}

}  // namespace
}  // namespace platehand::app
