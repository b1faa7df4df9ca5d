#include <gtest/gtest.h>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "drivers/sim/in_process/sim_lab_drivers.hpp"
#include "drivers/sim/world/sim_params.hpp"
#include "drivers/sim/world/sim_world.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::sim {
namespace {

// The simulated battery drains by the time the base drives and stands, at the rates its
// header names, and is readable from any thread without touching the world.
TEST(SimMobileBase, TheBatteryDrainsWithDrivingAndStandingTime) {
  rt::VirtualClock clock(0);
  const config::LabConfig lab = config::default_lab_config();
  SimWorld world(parse_sim_params(config::default_robot_config()), lab, 1, clock);
  SimMobileBase base(world);
  ASSERT_EQ(base.configure(), hal::CallbackReturn::kSuccess);
  ASSERT_EQ(base.activate(), hal::CallbackReturn::kSuccess);
  hal::BaseBattery b = base.battery();
  ASSERT_TRUE(b.known);
  EXPECT_DOUBLE_EQ(b.charge_percent, SimMobileBase::kStartChargePercent);
  EXPECT_FALSE(b.charging) << "the simulated lab has no charger";

  clock.advance(600'000'000'000);  // ten minutes standing
  (void)base.motion();
  b = base.battery();
  const double after_standing = SimMobileBase::kStartChargePercent - 600 * SimMobileBase::kDrainStandingPercentPerS;
  EXPECT_NEAR(b.charge_percent, after_standing, 1e-9);
  EXPECT_EQ(b.reported_ns, 600'000'000'000);

  const std::string far_station = lab.stations.back().name;
  ASSERT_EQ(base.navigate_to(far_station), hal::BaseRequestStatus::kAccepted);
  const std::int64_t start_ns = clock.now_ns(), end_ns = base.motion().expected_end_ns;
  ASSERT_GT(end_ns, start_ns);
  clock.advance(end_ns - start_ns + 100'000'000'000);  // the drive, then 100 s standing
  EXPECT_EQ(base.motion().state, hal::BaseMotionState::kArrived);
  const double drive_s = static_cast<double>(end_ns - start_ns) * 1e-9;
  EXPECT_NEAR(base.battery().charge_percent,
              after_standing - drive_s * SimMobileBase::kDrainDrivingPercentPerS - 100 * SimMobileBase::kDrainStandingPercentPerS,
              1e-9);
  EXPECT_LT(base.battery().charge_percent, after_standing);
}

}  // namespace
}  // namespace platehand::drivers::sim
