// The device table: every device has a driver, no (type, device) pair is claimed twice,
// each entry serving a device has that device's factory, and an unknown type is refused
// by name with the types that exist.
#include <set>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "config/robot_config.hpp"
#include "tools/bringup/device_table.hpp"

namespace platehand::bringup {
namespace {

using config::DriverDevice;

bool has_factory(const drivers::DriverEntry& e, DriverDevice device) {
  switch (device) {
    case DriverDevice::kR1:
    case DriverDevice::kR2: return e.make_arm != nullptr;
    case DriverDevice::kR1Ft: return e.make_force_torque != nullptr;
    case DriverDevice::kR1Gripper:
    case DriverDevice::kR2Gripper: return e.make_gripper != nullptr;
    case DriverDevice::kCamera: return e.make_camera != nullptr;
    case DriverDevice::kBase: return e.make_base != nullptr;
    case DriverDevice::kInstruments: return e.make_instrument != nullptr;
  }
  return false;
}

TEST(DeviceTable, EveryDeviceCanBeSimulatedAndEachServedDeviceHasItsFactory) {
  for (const DriverDevice device : config::kDriverDeviceList) {
    const config::RobotConfig c = config::default_robot_config();  // every device type: sim
    EXPECT_TRUE(entry_for(c, device).answers_to("sim")) << config::to_string(device);
  }
  for (const drivers::DriverEntry* e : device_table()) {
    ASSERT_FALSE(e->types.empty());
    ASSERT_NE(e->check, nullptr) << e->types.front();
    for (const DriverDevice device : e->devices) EXPECT_TRUE(has_factory(*e, device)) << e->types.front() << " for " << config::to_string(device);
  }
}

TEST(DeviceTable, NoTypeIsClaimedTwiceForOneDevice) {
  std::set<std::pair<std::string, DriverDevice>> seen;
  for (const drivers::DriverEntry* e : device_table())
    for (const std::string& type : e->types)
      for (const DriverDevice device : e->devices)
        EXPECT_TRUE(seen.insert({type, device}).second) << type << " for " << config::to_string(device) << " twice";
}

TEST(DeviceTable, TypesPerDeviceAreTheTablesOwn) {
  EXPECT_EQ(driver_types_for(DriverDevice::kR1), "sim, abb_egm");
  EXPECT_EQ(driver_types_for(DriverDevice::kR2Gripper), "sim, onrobot, canopen_402");
  EXPECT_EQ(driver_types_for(DriverDevice::kCamera), "sim, v4l2, images, stream");
  EXPECT_EQ(driver_types_for(DriverDevice::kInstruments), "sim, hil");
}

TEST(DeviceTable, AnUnknownTypeIsRefusedByItsKeyWithTheTypesThatExist) {
  config::RobotConfig c = config::default_robot_config();
  c.drivers.r1_ft.type = "ati_mini45";
  try {
    check_driver_config(c);
    FAIL() << "accepted an unknown type";
  } catch (const config::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("drivers.r1_ft.type"), std::string::npos) << what;
    EXPECT_NE(what.find("ati_mini45"), std::string::npos) << what;
    EXPECT_NE(what.find("sim, robotous_rft"), std::string::npos) << what;
  }
  // A type that exists, for a device it does not drive.
  c.drivers.r1_ft.type = "abb_egm";
  EXPECT_THROW(check_driver_config(c), config::ConfigError);
}

TEST(DeviceTable, ABusPeerThatNeedsTheRealClockIsRefusedOnTheVirtualOne) {
  config::RobotConfig c = config::default_robot_config();
  ASSERT_EQ(c.loop.clock, config::ClockKind::kVirtual);
  c.drivers.r1.type = "abb_egm";
  c.drivers.r1.peer = config::PeerKind::kSim;
  try {
    check_driver_config(c);
    FAIL() << "accepted abb_egm with peer: sim on the virtual clock";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("drivers.r1.peer"), std::string::npos) << e.what();
  }
}

TEST(DeviceTable, StaleLimitsComeFromTheEntriesThatHaveThem) {
  config::RobotConfig c = config::default_robot_config();
  EXPECT_EQ(arm_stale_after_ns(c), c.loop.stale_after_ns);
  EXPECT_EQ(force_torque_stale_after_ns(c), c.loop.stale_after_ns);
  c.loop.clock = config::ClockKind::kReal;
  c.drivers.r1.type = "abb_egm";
  c.drivers.r1.params["stale_after_ms"] = 40.0;
  EXPECT_EQ(arm_stale_after_ns(c), 40'000'000);
}

}  // namespace
}  // namespace platehand::bringup
