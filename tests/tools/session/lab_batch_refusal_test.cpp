// A batch's fixtures and its refusal before anything moves: cheap enough for the
// sanitizer builds (whole batches are lab_batch_test's, label scenario).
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

TEST(LabBatch, StoresThatDisagreeWithTheBatchRefuseItBeforeAnythingMoves) {
  LabSession s(robot, lab, 1, fsm::Strategy::kCvTf);
  s.world().remove_plate();
  s.world().add_plate("P001", "plate_storage", 4);  // not in slot 0, where the batch says it is
  const BatchRecord b = s.run_batch(config::protocol_batch_config(lab, 1), Policy::kDispatch, {}, /*put_plates=*/false);
  EXPECT_FALSE(b.completed);
  EXPECT_TRUE(b.steps.empty());
  EXPECT_NE(b.failure.find("plate_storage reports slot 0 empty, but custody has plate P001 there"), std::string::npos) << b.failure;
}

TEST(LabBatch, TheWorldRefusesImpossibleFixtures) {
  LabSession s(robot, lab, 1, fsm::Strategy::kCvTf);
  s.world().remove_plate();
  s.world().add_plate("A", "plate_storage", 0);
  EXPECT_THROW(s.world().add_plate("A", "plate_storage", 1), std::invalid_argument);   // the id again
  EXPECT_THROW(s.world().add_plate("B", "plate_storage", 0), std::invalid_argument);   // a taken slot
  EXPECT_THROW(s.world().add_plate("B", "plate_storage", 12), std::invalid_argument);  // no such slot
  EXPECT_THROW(s.world().add_plate("B", "plate_sealer", 0), std::invalid_argument);    // a processor has no slots
  EXPECT_THROW(s.world().add_plate("B", "oven", -1), std::invalid_argument);
  s.world().add_plate("B", "plate_sealer", -1);
  EXPECT_THROW(s.world().add_plate("C", "plate_sealer", -1), std::invalid_argument);   // its nest is taken
  EXPECT_EQ(s.world().plates().size(), 2u);
  EXPECT_EQ(s.world().plates_outside_discard(), 2);
}

}  // namespace
}  // namespace platehand::app
