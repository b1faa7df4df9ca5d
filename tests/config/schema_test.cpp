#include "config/schema.hpp"

#include <functional>
#include <set>

#include <gtest/gtest.h>

#include "config/lab_config.hpp"
#include "config/robot_config.hpp"
#include "hal/command_check.hpp"

namespace platehand::config {
namespace {

// Leaves of a document not covered by a schema entry (at the leaf or an ancestor).
std::vector<std::string> uncovered(const std::string& document, const YAML::Node& root) {
  std::vector<std::string> out;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n, const std::string& path) {
    if (!path.empty() && find_schema_entry(document, path)) return;
    if (n.IsMap()) {
      for (const auto& kv : n) walk(kv.second, path.empty() ? kv.first.Scalar() : path + "." + kv.first.Scalar());
    } else if (n.IsSequence()) {
      for (std::size_t i = 0; i < n.size(); ++i) walk(n[i], path + "[" + std::to_string(i) + "]");
    } else {
      out.push_back(path);
    }
  };
  walk(root, "");
  return out;
}

TEST(ConfigSchema, EveryKeyOfTheBuiltInFilesIsInTheSchema) {
  EXPECT_EQ(uncovered("robot", YAML::Load(default_robot_yaml())), std::vector<std::string>{});
  EXPECT_EQ(uncovered("lab", YAML::Load(default_lab_yaml())), std::vector<std::string>{});
  EXPECT_EQ(uncovered("lab", YAML::Load(mockup_lab_yaml())), std::vector<std::string>{});
}

// Keys the built-in files leave out on purpose; anything else in the schema must have a
// built-in default, so `config schema` never shows a key the loader does not know.
TEST(ConfigSchema, EveryEntryHasABuiltInDefaultOrIsAKnownOptionalKey) {
  const std::set<std::string> optional = {"drivers.*.peer",
                                          "drivers.*.params",
                                          "robot.camera_mount_file",
                                          "sim.arms.*.workspace_centre_mm",
                                          "sim.arms.*.max_speed_mm_s",
                                          "sim.arms.*.max_accel_mm_s2",
                                          "vision.calibration_file",
                                          "instruments[].touch_boxes",
                                          "instruments[].box_mm",
                                          "instruments[].marker.family",
                                          "stations[].navigate_mission",
                                          "stations[].dock_mission",
                                          // platehand hil's endpoints: defaults in drivers/sim/hil/hil_world.hpp
                                          "sim.hil.bind_address", "sim.hil.controller_address", "sim.hil.egm_r1_port",
                                          "sim.hil.egm_r2_port", "sim.hil.ft_bus", "sim.hil.r1_gripper_port",
                                          "sim.hil.r2_gripper", "sim.hil.r2_gripper_port", "sim.hil.camera_port", "sim.hil.camera_fps",
                                          "sim.hil.mir_port", "sim.hil.instruments_port", "sim.hil.mir_user",
                                          "sim.hil.mir_password", "sim.hil.controller_stale_after_ms", "sim.hil.map_error_mm",
                                          "sim.hil.map_error_deg",
                                          // robot.yaml fleet: is absent by default (the robot is in no fleet);
                                          // its defaults are config::FleetMembership's
                                          "fleet.broker", "fleet.serial_number", "fleet.manufacturer", "fleet.interface_name",
                                          "fleet.username", "fleet.password_file", "fleet.ca_file", "fleet.cert_file",
                                          "fleet.key_file", "fleet.keepalive_s", "fleet.state_interval_s"};
  for (const char* document : {"robot", "lab"}) {
    for (const SchemaEntry& e : schema(document)) {
      if (!optional.count(e.key)) {
        EXPECT_NE(schema_default_text(document, e), "") << document << ": " << e.key;
      }
    }
  }
}

// Sets `path` (schema syntax: [] = element 0, * = the first key) in a copy of `root`.
YAML::Node with_value(const YAML::Node& root, const std::string& key, const YAML::Node& value) {
  YAML::Node copy = YAML::Clone(root);
  std::vector<std::string> parts;
  std::string part;
  for (char c : key + ".") {
    if (c == '.' || c == '[') {
      if (!part.empty()) parts.push_back(part);
      part.clear();
      if (c == '[') parts.push_back("[]");
    } else if (c != ']') {
      part.push_back(c);
    }
  }
  std::function<void(YAML::Node, std::size_t)> set = [&](YAML::Node n, std::size_t i) {
    const std::string& p = parts[i];
    const bool last = i + 1 == parts.size();
    if (p == "[]") {
      if (last) n[0] = value;
      else set(n[0], i + 1);
    } else if (p == "*") {
      const std::string first = n.begin()->first.Scalar();
      if (last) n[first] = value;
      else set(n[first], i + 1);
    } else {
      if (last) n[p] = value;
      else set(n[p], i + 1);
    }
  };
  set(copy, 0);
  return copy;
}

std::string emit(const YAML::Node& n) {
  YAML::Emitter out;
  out << n;
  return out.c_str();
}

// One validator: for every bounded number, a value past its bound is refused at load,
// naming the key, for keys parsed by the config layer and by the sim drivers alike.
TEST(ConfigSchema, EveryBoundIsEnforcedAtLoad) {
  int checked = 0;
  for (const char* document : {"robot", "lab"}) {
    const YAML::Node root = YAML::Load(std::string(document) == "robot" ? default_robot_yaml() : default_lab_yaml());
    for (const SchemaEntry& e : schema(document)) {
      if ((e.type != config::SchemaType::kNumber && e.type != config::SchemaType::kInteger) || schema_default_text(document, e).empty()) continue;
      for (const double bad : {e.max ? *e.max * 2 + 1 : 0.0, e.min ? *e.min - 1 : (e.above ? *e.above : 0.0)}) {
        if (bad == 0.0 && !(e.min || e.above)) continue;
        if (!(e.max || e.min || e.above)) continue;
        if (e.within(bad)) continue;
        const std::string text = emit(with_value(root, e.key, YAML::Node(bad)));
        try {
          if (std::string(document) == "robot") (void)load_robot_config_text(text, "bounds.yaml");
          else (void)load_lab_config_text(text, "bounds.yaml");
          ADD_FAILURE() << e.key << " = " << bad << " was accepted";
        } catch (const ConfigError& error) {
          EXPECT_NE(error.key().find(e.key.substr(e.key.rfind('.') + 1)), std::string::npos) << e.key << ": " << error.what();
          ++checked;
        }
      }
    }
  }
  EXPECT_GT(checked, 80);
}

// touch.force_limit_n becomes every touch command's force limit, which the RT command
// check refuses above hal::CommandLimits::max_force_limit_n: the config may allow no more,
// or a valid config would give a touch that every cycle refuses.
TEST(ConfigSchema, TheTouchForceLimitsBoundIsTheCommandChecksBound) {
  EXPECT_EQ(schema_entry("robot", "touch.force_limit_n").upper_bound(), hal::CommandLimits{}.max_force_limit_n);
  EXPECT_THROW((void)load_robot_config_text("touch: {force_limit_n: 61}", "t.yaml"), ConfigError);
  EXPECT_NO_THROW((void)load_robot_config_text("touch: {force_limit_n: 60, abort_force_n: 55}", "t.yaml"));
}

TEST(ConfigSchema, WholeNumbersAndChoicesAreChecked) {
  EXPECT_THROW((void)load_robot_config_text("rt: {cpu: 0.5}", "t.yaml"), ConfigError);
  EXPECT_THROW((void)load_robot_config_text("vision: {refinement: sharpen}", "t.yaml"), ConfigError);
  EXPECT_THROW((void)load_robot_config_text("rt: {lock_memory: maybe}", "t.yaml"), ConfigError);
}

TEST(ConfigSchema, MarkdownHasARowPerEntry) {
  const std::string md = schema_markdown();
  for (const char* document : {"robot", "lab"}) {
    for (const SchemaEntry& e : schema(document)) {
      EXPECT_NE(md.find("| `" + e.key + "` |"), std::string::npos) << e.key;
    }
  }
}

}  // namespace
}  // namespace platehand::config
