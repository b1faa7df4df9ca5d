#pragma once
// The lab: stations (waypoint, VL marker, instrument), instruments (geometry, marker,
// touch plan, handover, nest, run time), the mobile base's localisation noise and speeds,
// and the protocol. Non-RT; errors are ConfigError naming file, key and reason.
#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "config/yaml_reader.hpp"
#include "geometry/handover.hpp"
#include "geometry/touch_plan.hpp"

namespace platehand::config {

enum class InstrumentKind { kStorage, kProcessor, kDiscard };

struct InstrumentBox {  // in the instrument frame (origin at the touch corner)
  Eigen::Isometry3d T_inst_box = Eigen::Isometry3d::Identity();
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();
};

struct NestGeometry {
  Eigen::Vector2d pocket_m{0.1288, 0.0865};  // inner size of the pocket
  double chamfer_m = 0.002;                  // lead-in on the pocket walls
  double lip_m = 0.003;                      // wall height above the seat
};

struct InstrumentConfig {
  std::string name;
  InstrumentKind kind = InstrumentKind::kProcessor;
  Eigen::Isometry3d T_map_inst = Eigen::Isometry3d::Identity();  // true placement in the room
  std::vector<InstrumentBox> boxes;   // rigid geometry the probe can touch
  int marker_id = 0;
  std::string marker_family;          // "stag_hd21", "apriltag_36h11", ...; empty: the robot's vision.dictionary
  double marker_size_m = 0.040;
  Eigen::Isometry3d T_inst_marker = Eigen::Isometry3d::Identity();
  geometry::TouchPlanSpec touch;      // relative to the corner, i.e. to the marker through T_inst_marker
  Eigen::Isometry3d T_inst_handover = Eigen::Isometry3d::Identity();
  geometry::HandoverApproach approach;
  NestGeometry nest;
  double run_s = 0.0;
  int slots = 1;  // plates it holds: 1 for a processor; storage and discard have several
};

struct StationConfig {
  std::string name;
  Eigen::Isometry3d T_map_waypoint = Eigen::Isometry3d::Identity();  // where the base parks
  std::string vl_marker;
  std::string instrument;
  std::string navigate_mission;  // the base's mission that drives here (MiR); default: the station's name
  std::string dock_mission;      // the base's mission that docks at vl_marker; default: the marker's name
};

struct BaseConfig {
  double slam_error_m = 0.050, slam_error_rad = 0.035;  // after navigation (uniform bounds)
  double vl_error_m = 0.010, vl_error_rad = 0.009;      // after VL docking
  double speed_mps = 0.4;
  double dock_time_s = 8.0;
};

// CV+TF at an instrument it has touched before: touch again at every visit (the study),
// or only when one marker look disagrees with the remembered pose (then the touch pose,
// held relative to the marker, is placed on the new look).
enum class LocalizeMode { kEveryVisit, kOnChange };
const char* to_string(LocalizeMode mode) noexcept;
// "every_visit" or "on_change"; none for anything else.
std::optional<LocalizeMode> parse_localize_mode(std::string_view text) noexcept;

enum class StepAction { kPick, kPlace, kRun };
const char* to_string(StepAction action) noexcept;
bool parse_step_action(const std::string& text, StepAction& out) noexcept;  // "pick", "place", "run"

struct ProtocolStep {
  std::string station;
  StepAction action = StepAction::kPick;
};

struct LabConfig {
  std::string source;
  BaseConfig base;
  std::vector<InstrumentConfig> instruments;
  std::vector<StationConfig> stations;
  std::vector<ProtocolStep> protocol;
  double plate_grip_error_m = 0.0003;
  double marker_moved_threshold_m = 0.015;  // marker differs this much from memory: full relocalisation
  double residual_threshold_m = 0.25e-3;    // touch fit RMS beyond this: localise again
  // CV+TF docks at the VL marker before the camera step, as the study does for the real
  // instruments (section 4.2); its mockup test (section 4.1) navigated CV+TF by SLAM alone.
  bool cv_tf_docks = true;
  LocalizeMode localize = LocalizeMode::kOnChange;

  const InstrumentConfig& instrument(const std::string& name) const;  // std::out_of_range if none
  bool has_instrument(const std::string& name) const noexcept;
  // The storage instrument a fresh plate starts in (the first of kind storage), or null.
  const InstrumentConfig* storage() const noexcept;
  const StationConfig& station(const std::string& name) const;
};

LabConfig load_lab_config(const std::string& path);
LabConfig load_lab_config_text(const std::string& text, const std::string& label);
LabConfig default_lab_config();
const std::string& default_lab_yaml();
const std::string& mockup_lab_yaml();  // the study's mockup bench (experiment mockup)

}  // namespace platehand::config
