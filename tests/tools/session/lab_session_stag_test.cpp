// The CMC protocol on a lab whose instruments carry the study's STag markers (HD21): the
// simulated camera prints them from their geometry, the executor reads them with the STag
// detector, and every placement scores 1.
#include <gtest/gtest.h>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "tools/session/lab_session.hpp"

namespace platehand::app {
namespace {

TEST(LabSessionStag, TheCmcProtocolWithStagMarkersOnEveryInstrumentPlacesEveryPlate) {
  const config::RobotConfig robot = config::default_robot_config();
  config::LabConfig lab = config::default_lab_config();
  for (auto& instrument : lab.instruments) instrument.marker_family = "stag_hd21";
  LabSession session(robot, lab, 1, fsm::Strategy::kCvTf);
  const fsm::executor::RunRecord run = session.run_protocol(0);
  ASSERT_TRUE(run.completed) << run.failure;
  int placements = 0;
  for (const auto& step : run.steps)
    if (step.action == config::StepAction::kPlace) {
      ++placements;
      EXPECT_EQ(step.score, 1.0) << step.station << ": " << step.judgement;
    }
  EXPECT_EQ(placements, 4);
}

TEST(LabSessionStag, AnIdOutsideTheRobotsFamilyIsRefusedAtStartNamingTheInstrument) {
  config::RobotConfig robot = config::default_robot_config();
  robot.vision.dictionary = "stag_hd23";  // ids 0 to 5; the sealer's marker is 7
  const config::LabConfig lab = config::default_lab_config();
  try {
    LabSession session(robot, lab, 1, fsm::Strategy::kCvTf);
    FAIL() << "a marker id the family does not have was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("is not in stag_hd23"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace platehand::app
