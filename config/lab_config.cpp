#include "config/lab_config.hpp"

#include "geometry/marker/dictionary_names.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "config/robot_config.hpp"
#include "config/schema.hpp"
#include "geometry/se3.hpp"

namespace platehand::config {

const char* to_string(LocalizeMode mode) noexcept {
  switch (mode) {
    case LocalizeMode::kEveryVisit: return "every_visit";
    case LocalizeMode::kOnChange: return "on_change";
  }
  return "?";
}

std::optional<LocalizeMode> parse_localize_mode(std::string_view text) noexcept {
  for (const LocalizeMode m : {LocalizeMode::kEveryVisit, LocalizeMode::kOnChange})
    if (text == to_string(m)) return m;
  return std::nullopt;
}

const char* to_string(StepAction a) noexcept {
  switch (a) {
    case StepAction::kPick: return "pick";
    case StepAction::kPlace: return "place";
    case StepAction::kRun: return "run";
  }
  return "?";
}

bool parse_step_action(const std::string& text, StepAction& out) noexcept {
  for (const StepAction a : {StepAction::kPick, StepAction::kPlace, StepAction::kRun})
    if (text == to_string(a)) {
      out = a;
      return true;
    }
  return false;
}

const InstrumentConfig& LabConfig::instrument(const std::string& name) const {
  for (const auto& i : instruments)
    if (i.name == name) return i;
  throw std::out_of_range("no instrument '" + name + "'");
}
const InstrumentConfig* LabConfig::storage() const noexcept {
  for (const auto& i : instruments)
    if (i.kind == InstrumentKind::kStorage) return &i;
  return nullptr;
}

bool LabConfig::has_instrument(const std::string& name) const noexcept {
  for (const auto& i : instruments)
    if (i.name == name) return true;
  return false;
}
const StationConfig& LabConfig::station(const std::string& name) const {
  for (const auto& s : stations)
    if (s.name == name) return s;
  throw std::out_of_range("no station '" + name + "'");
}

namespace {
constexpr double kMm = 1e-3;

Eigen::Vector3d vec3_positive(const YamlReader& r, const std::string& key) {
  const auto v = r.numbers<3>(key);
  for (double x : v)
    if (!(x > 0)) r.fail(key, "every size must be positive, got " + std::to_string(x));
  return Eigen::Vector3d(v[0], v[1], v[2]) * kMm;
}

// Does the planned touch point lie on its face of the instrument's boxes (not off an edge)?
bool on_a_face(const InstrumentConfig& inst, const geometry::PlannedTouch& t) {
  for (const auto& b : inst.boxes) {
    const Eigen::Vector3d p = b.T_inst_box.inverse() * t.point_ref;
    const Eigen::Vector3d n = b.T_inst_box.linear().transpose() * t.outward_normal_ref;
    const Eigen::Vector3d h = 0.5 * b.size_m;
    int axis = 0;
    n.cwiseAbs().maxCoeff(&axis);
    const double sign = n[axis] > 0 ? 1.0 : -1.0;
    if (std::abs(p[axis] - sign * h[axis]) > 1e-4) continue;
    bool inside = true;
    for (int k = 0; k < 3; ++k)
      if (k != axis && std::abs(p[k]) > h[k] - 0.006) inside = false;  // 6 mm clear of the edge (probe radius + margin)
    if (inside) return true;
  }
  return false;
}

InstrumentConfig read_instrument(const YamlReader& r) {
  r.only_keys({"name", "kind", "pose_in_map", "box_mm", "face3", "touch_boxes", "marker", "touch", "handover", "approach",
               "nest", "run_s", "slots"});
  InstrumentConfig c;
  c.name = r.text("name");
  const std::string kind = r.text_or("kind", "processor");
  if (kind == "storage") c.kind = InstrumentKind::kStorage;
  else if (kind == "processor") c.kind = InstrumentKind::kProcessor;
  else if (kind == "discard") c.kind = InstrumentKind::kDiscard;
  else r.fail("kind", "must be storage, processor or discard, got '" + kind + "'");
  c.T_map_inst = read_pose(r, "pose_in_map");
  const std::string face3 = r.text_or("face3", "+y");
  if (face3 != "+y" && face3 != "-y") r.fail("face3", "must be +y or -y (which side face 3 faces in the corner frame)");
  c.touch.face3_sign = face3 == "+y" ? 1.0 : -1.0;
  if (r.has("box_mm") == r.has("touch_boxes"))
    r.fail("box_mm", "give exactly one of box_mm (a plain box with its touch corner at the origin) or touch_boxes");
  if (r.has("box_mm")) {
    InstrumentBox b;
    b.size_m = vec3_positive(r, "box_mm");
    b.T_inst_box.translation() = Eigen::Vector3d(-0.5 * b.size_m.x(), -c.touch.face3_sign * 0.5 * b.size_m.y(), -0.5 * b.size_m.z());
    c.boxes.push_back(b);
  } else {
    for (const YamlReader& b : r.sequence("touch_boxes")) {
      b.only_keys({"size_mm", "pose"});
      InstrumentBox box;
      box.size_m = vec3_positive(b, "size_mm");
      box.T_inst_box = read_pose(b, "pose");
      c.boxes.push_back(box);
    }
    if (c.boxes.empty()) r.fail("touch_boxes", "needs at least one box");
  }
  const YamlReader m = r.child("marker");
  m.only_keys({"id", "family", "size_mm", "pose"});
  if (!m.has("id")) m.fail("id", "missing required key (the fiducial id printed on the instrument)");
  c.marker_id = static_cast<int>(m.integer_or("id", -1));
  if (m.has("family")) {
    c.marker_family = geometry::marker::canonical_dictionary_name(m.text("family"));
    if (!geometry::marker::is_known_dictionary(c.marker_family))
      m.fail("family", "unknown marker family '" + c.marker_family + "' (" + geometry::marker::dictionary_name_list() + ")");
    const int ids = geometry::marker::dictionary_size(c.marker_family);
    if (c.marker_id < 0 || c.marker_id >= ids)
      m.fail("id", c.marker_family + " has ids 0 to " + std::to_string(ids - 1) + ", not " + std::to_string(c.marker_id));
  }
  c.marker_size_m = m.positive_or("size_mm", 40.0) * kMm;
  c.T_inst_marker = read_pose(m, "pose");
  const YamlReader t = r.child_or_empty("touch");
  t.only_keys({"points_per_face", "spacing_mm", "inset_mm", "depth_mm"});
  if (t.has("points_per_face")) {
    const auto n = t.numbers<3>("points_per_face");
    std::array<int, 3> counts{static_cast<int>(n[0]), static_cast<int>(n[1]), static_cast<int>(n[2])};
    std::array<int, 3> sorted = counts;
    std::sort(sorted.begin(), sorted.end(), std::greater<int>());
    if (sorted[0] < 3 || sorted[1] < 2 || sorted[2] < 1 || counts[0] + counts[1] + counts[2] > 24)
      t.fail("points_per_face", "needs at least a 3-2-1 split and at most 24 points");
    c.touch.points_per_face = counts;
  }
  c.touch.spacing_m = t.positive_or("spacing_mm", 40.0) * kMm;
  c.touch.edge_inset_m = t.positive_or("inset_mm", 12.0) * kMm;
  c.touch.side_depth_m = t.positive_or("depth_mm", 12.0) * kMm;
  geometry::TouchPlan plan;
  geometry::plan_corner_touches(Eigen::Isometry3d::Identity(), c.touch, plan);
  for (int i = 0; i < plan.count; ++i)
    if (!on_a_face(c, plan.touches[static_cast<std::size_t>(i)]))
      t.fail("points_per_face", "touch point " + std::to_string(i) + " on face " +
                                    std::to_string(plan.touches[static_cast<std::size_t>(i)].face) +
                                    " is not on that face of the instrument (reduce spacing_mm/inset_mm/depth_mm)");
  c.T_inst_handover = read_pose(r, "handover");
  const YamlReader a = r.child_or_empty("approach");
  a.only_keys({"clearance_mm", "retreat_mm", "release_drop_mm"});
  c.approach.clearance_m = a.positive_or("clearance_mm", 30.0) * kMm;
  c.approach.retreat_m = a.positive_or("retreat_mm", 40.0) * kMm;
  c.approach.release_drop_m = a.non_negative_or("release_drop_mm", 1.0) * kMm;
  const YamlReader n = r.child("nest");
  n.only_keys({"pocket_mm", "chamfer_mm", "lip_mm"});
  const auto pocket = n.numbers<2>("pocket_mm");
  if (!(pocket[0] > 127.76) || !(pocket[1] > 85.48))
    n.fail("pocket_mm", "the pocket must be larger than the ANSI/SLAS plate (127.76 x 85.48 mm)");
  c.nest.pocket_m = Eigen::Vector2d(pocket[0], pocket[1]) * kMm;
  c.nest.chamfer_m = n.non_negative_or("chamfer_mm", 2.0) * kMm;
  c.nest.lip_m = n.positive_or("lip_mm", 3.0) * kMm;
  c.run_s = r.non_negative_or("run_s", 0.0);
  c.slots = static_cast<int>(r.integer_or("slots", 1));
  if (c.slots < 1) r.fail("slots", "must be at least 1");
  if (c.slots > 64) r.fail("slots", "must be at most 64 (a store reports its full slots as one 64-bit mask)");
  if (c.kind == InstrumentKind::kProcessor && c.slots != 1) r.fail("slots", "a processor's site holds one plate (slots: 1)");
  return c;
}
}  // namespace

LabConfig parse_lab(const YamlReader& root) {
  LabConfig lab;
  lab.source = root.file();
  root.only_keys({"name", "base", "instruments", "stations", "protocol", "plate_grip_error_mm",
                  "marker_moved_threshold_mm", "residual_threshold_mm", "cv_tf_docks", "localize"});
  check_against_schema(root, "lab");  // types and bounds of every key (config/default/schema.yaml)
  const YamlReader b = root.child_or_empty("base");
  b.only_keys({"slam_error_mm", "slam_error_deg", "vl_error_mm", "vl_error_deg", "speed_mm_s", "dock_time_s"});
  lab.base.slam_error_m = b.non_negative_or("slam_error_mm", 50) * kMm;
  lab.base.slam_error_rad = geometry::deg_to_rad(b.non_negative_or("slam_error_deg", 2.0));
  lab.base.vl_error_m = b.non_negative_or("vl_error_mm", 10) * kMm;
  lab.base.vl_error_rad = geometry::deg_to_rad(b.non_negative_or("vl_error_deg", 0.5));
  lab.base.speed_mps = b.positive_or("speed_mm_s", 400) * kMm;
  lab.base.dock_time_s = b.non_negative_or("dock_time_s", 8.0);
  lab.plate_grip_error_m = root.non_negative_or("plate_grip_error_mm", 0.3) * kMm;
  lab.marker_moved_threshold_m = root.positive_or("marker_moved_threshold_mm", 15.0) * kMm;
  lab.residual_threshold_m = root.positive_or("residual_threshold_mm", 0.25) * kMm;
  lab.cv_tf_docks = root.boolean_or("cv_tf_docks", true);
  const std::string localize = root.text_or("localize", "on_change");
  const std::optional<LocalizeMode> mode = parse_localize_mode(localize);
  if (!mode) root.fail("localize", "must be 'every_visit' or 'on_change', got '" + localize + "'");
  lab.localize = *mode;
  std::set<std::string> names;
  std::map<int, std::string> marker_owner;  // the camera tells instruments apart by marker id
  for (const YamlReader& r : root.sequence("instruments")) {
    InstrumentConfig c = read_instrument(r);
    if (!names.insert(c.name).second) r.fail("name", "duplicate instrument name '" + c.name + "'");
    if (const auto [it, fresh] = marker_owner.emplace(c.marker_id, c.name); !fresh)
      r.fail("marker.id", "marker id " + std::to_string(c.marker_id) + " is already " + it->second + "'s");
    lab.instruments.push_back(c);
  }
  std::set<std::string> station_names;
  for (const YamlReader& r : root.sequence("stations")) {
    r.only_keys({"name", "waypoint", "vl_marker", "instrument", "navigate_mission", "dock_mission"});
    StationConfig s;
    s.name = r.text("name");
    const YamlReader w = r.child("waypoint");
    w.only_keys({"xy_mm", "yaw_deg"});
    const auto xy = w.numbers<2>("xy_mm");
    s.T_map_waypoint = geometry::make_pose_rpy(xy[0] * kMm, xy[1] * kMm, 0, 0, 0, geometry::deg_to_rad(w.number_or("yaw_deg", 0)));
    s.vl_marker = r.text("vl_marker");
    s.instrument = r.text("instrument");
    // A base that drives by named missions (MiR): these names, else the station's and the marker's.
    s.navigate_mission = r.text_or("navigate_mission", s.name);
    s.dock_mission = r.text_or("dock_mission", s.vl_marker);
    if (s.navigate_mission.empty()) r.fail("navigate_mission", "must not be empty");
    if (s.dock_mission.empty()) r.fail("dock_mission", "must not be empty");
    if (!names.count(s.instrument)) r.fail("instrument", "unknown instrument '" + s.instrument + "'");
    if (!station_names.insert(s.name).second) r.fail("name", "duplicate station name '" + s.name + "'");
    lab.stations.push_back(s);
  }
  const auto steps = root.sequence("protocol");
  if (steps.empty()) root.fail("protocol", "needs at least one step");
  for (const YamlReader& r : steps) {
    r.only_keys({"station", "action"});
    ProtocolStep p;
    p.station = r.text("station");
    if (!station_names.count(p.station)) r.fail("station", "unknown station '" + p.station + "'");
    const std::string a = r.text("action");
    if (!parse_step_action(a, p.action)) r.fail("action", "must be pick, place or run, got '" + a + "'");
    lab.protocol.push_back(p);
  }
  return lab;
}

// A user lab file changes exactly the keys it names of the built-in lab (lists such as
// instruments, stations and protocol replace the built-in ones whole).
LabConfig load_lab_config(const std::string& path) {
  return parse_lab(YamlReader::overlay(YamlReader::from_text(default_lab_yaml(), "<built-in lab.yaml>"),
                                       YamlReader::from_file(path)));
}
LabConfig load_lab_config_text(const std::string& text, const std::string& label) {
  return parse_lab(YamlReader::from_text(text, label));  // a whole lab (the built-in ones)
}
LabConfig default_lab_config() { return load_lab_config_text(default_lab_yaml(), "<built-in lab.yaml>"); }

}  // namespace platehand::config
