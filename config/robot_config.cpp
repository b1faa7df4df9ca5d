#include "config/robot_config.hpp"

#include <algorithm>

#include "config/schema.hpp"
#include "geometry/marker/dictionary_names.hpp"
#include "geometry/se3.hpp"

namespace platehand::config {

namespace {
constexpr double kMm = 1e-3;

void read_robot(const YamlReader& r, RobotBeliefs& b) {
  r.only_keys({"r1_base", "r2_base", "probe_sphere_diameter_mm", "camera_mount", "camera_mount_file", "plate"});
  if (r.has("r1_base")) b.T_world_R1base = read_pose(r, "r1_base");
  if (r.has("r2_base")) b.T_world_R2base = read_pose(r, "r2_base");
  b.probe_radius_m = 0.5 * r.positive_or("probe_sphere_diameter_mm", 2.0 * b.probe_radius_m / kMm) * kMm;
  if (r.has("camera_mount")) b.T_R1tool_cam = read_pose(r, "camera_mount");
  b.camera_mount_file = r.text_or("camera_mount_file", "");
  const YamlReader plate = r.child_or_empty("plate");
  plate.only_keys({"length_mm", "width_mm", "height_mm"});
  b.plate_length_m = plate.positive_or("length_mm", b.plate_length_m / kMm) * kMm;
  b.plate_width_m = plate.positive_or("width_mm", b.plate_width_m / kMm) * kMm;
  b.plate_height_m = plate.positive_or("height_mm", b.plate_height_m / kMm) * kMm;
}

void read_touch(const YamlReader& t, TouchConfig& c) {
  t.only_keys({"approach_speed_mm_s", "max_travel_mm", "standoff_mm", "retract_mm", "stiffness_n_per_mm",
               "damping_n_s_per_mm", "force_limit_n", "abort_force_n", "transfer_contact_force_n", "detector"});
  c.approach_speed_mps = t.positive_or("approach_speed_mm_s", c.approach_speed_mps / kMm) * kMm;
  c.max_travel_m = t.positive_or("max_travel_mm", c.max_travel_m / kMm) * kMm;
  c.standoff_m = t.positive_or("standoff_mm", c.standoff_m / kMm) * kMm;
  c.retract_m = t.non_negative_or("retract_mm", c.retract_m / kMm) * kMm;
  TouchParams& p = c.params;
  // Lengths are mm in every key, so the gains are per mm too.
  p.stiffness_npm = t.positive_or("stiffness_n_per_mm", p.stiffness_npm * kMm) / kMm;
  p.damping_nspm = t.non_negative_or("damping_n_s_per_mm", p.damping_nspm * kMm) / kMm;
  p.force_limit_n = t.positive_or("force_limit_n", p.force_limit_n);
  p.abort_force_n = t.positive_or("abort_force_n", p.abort_force_n);
  p.transfer_contact_force_n = t.positive_or("transfer_contact_force_n", p.transfer_contact_force_n);
  const YamlReader d = t.child_or_empty("detector");
  d.only_keys({"arm_fraction", "zero_band_fraction", "debounce_samples", "force_confirm_n", "force_backstop_n"});
  p.detector.arm_fraction = d.positive_or("arm_fraction", p.detector.arm_fraction);
  p.detector.zero_band_fraction = d.non_negative_or("zero_band_fraction", p.detector.zero_band_fraction);
  p.detector.debounce_samples = static_cast<int>(d.integer_or("debounce_samples", p.detector.debounce_samples));
  p.detector.force_confirm_n = d.positive_or("force_confirm_n", p.detector.force_confirm_n);
  p.detector.force_backstop_n = d.positive_or("force_backstop_n", p.detector.force_backstop_n);
  if (p.detector.zero_band_fraction >= p.detector.arm_fraction)
    d.fail("zero_band_fraction", "must be below arm_fraction, or the detector could never arm and fire");
  p.detector.approach_speed_mps = c.approach_speed_mps;
  p.detector.max_travel_m = c.max_travel_m;
}

void read_insertion(const YamlReader& n, InsertionConfig& c, double transfer_contact_force_n) {
  n.only_keys({"seat_force_n", "speed_mm_s", "search_mm"});
  c.seat_force_n = n.positive_or("seat_force_n", c.seat_force_n);
  c.speed_mps = n.positive_or("speed_mm_s", c.speed_mps / kMm) * kMm;
  c.search_m = n.positive_or("search_mm", c.search_m / kMm) * kMm;
  if (c.seat_force_n >= transfer_contact_force_n)
    n.fail("seat_force_n", "must be below touch.transfer_contact_force_n (" + std::to_string(transfer_contact_force_n) +
                               " N), or the force watch would stop the insertion before it felt the seat");
}

void read_vision(const YamlReader& v, VisionConfig& c) {
  v.only_keys({"dictionary", "refinement", "camera", "calibration_file", "frames_per_estimate", "standoff_mm",
               "search_offsets_mm"});
  c.dictionary = v.text_or("dictionary", c.dictionary);
  c.dictionary = geometry::marker::canonical_dictionary_name(c.dictionary);
  if (!geometry::marker::is_known_dictionary(c.dictionary))
    v.fail("dictionary", "unknown marker dictionary '" + c.dictionary + "' (" + geometry::marker::dictionary_name_list() +
                             ", or OpenCV's DICT_ names)");
  c.refinement = v.text_or("refinement", c.refinement);
  static const char* kRefinements[] = {"none", "subpixel", "contour", "apriltag", "edge_fit"};
  if (std::none_of(std::begin(kRefinements), std::end(kRefinements), [&](const char* d) { return c.refinement == d; }))
    v.fail("refinement", "must be none, subpixel, contour, apriltag or edge_fit");
  const YamlReader cam = v.child_or_empty("camera");
  cam.only_keys({"width", "height", "fx", "fy", "cx", "cy", "distortion"});
  c.camera.width_px = static_cast<int>(cam.integer_or("width", c.camera.width_px));
  c.camera.height_px = static_cast<int>(cam.integer_or("height", c.camera.height_px));
  c.camera.fx = cam.positive_or("fx", c.camera.fx);
  c.camera.fy = cam.positive_or("fy", c.camera.fy);
  c.camera.cx = cam.number_or("cx", (c.camera.width_px - 1) / 2.0);
  c.camera.cy = cam.number_or("cy", (c.camera.height_px - 1) / 2.0);
  if (cam.has("distortion")) {
    const auto d = cam.numbers<5>("distortion");
    for (std::size_t i = 0; i < 5; ++i) c.camera.distortion[i] = d[i];
  }
  c.calibration_file = v.text_or("calibration_file", "");
  c.frames_per_estimate = static_cast<int>(v.integer_or("frames_per_estimate", c.frames_per_estimate));
  c.standoff_m = v.positive_or("standoff_mm", c.standoff_m * 1e3) * 1e-3;
  if (v.has("search_offsets_mm")) {
    const YAML::Node list = v.node()["search_offsets_mm"];
    if (!list.IsSequence()) v.fail("search_offsets_mm", "expected a list of [x, y, z] offsets");
    c.search_offsets_m.clear();
    for (std::size_t i = 0; i < list.size(); ++i) {
      YAML::Node wrap;
      wrap["p"] = list[i];
      const auto p = YamlReader(wrap, v.file(), v.key_path("search_offsets_mm[" + std::to_string(i) + "]")).numbers<3>("p");
      c.search_offsets_m.emplace_back(p[0] * kMm, p[1] * kMm, p[2] * kMm);
    }
  }
}

RobotConfig parse(const YamlReader& root) {
  RobotConfig c;
  c.source = root.file();
  root.only_keys({"loop", "rt", "drivers", "robot", "sim", "touch", "insertion", "vision", "jobs", "fleet"});
  check_against_schema(root, "robot");  // types and bounds of every key (config/default/schema.yaml)
  const YamlReader fleet = root.child_or_empty("fleet");
  fleet.only_keys({"broker", "serial_number", "manufacturer", "interface_name", "username", "password_file", "ca_file", "cert_file",
                   "key_file", "keepalive_s", "state_interval_s"});
  FleetMembership& f = c.fleet;
  f.broker = fleet.text_or("broker", "");
  f.serial_number = fleet.text_or("serial_number", "");
  f.manufacturer = fleet.text_or("manufacturer", f.manufacturer);
  f.interface_name = fleet.text_or("interface_name", f.interface_name);
  f.username = fleet.text_or("username", "");
  f.password_file = fleet.text_or("password_file", "");
  f.ca_file = fleet.text_or("ca_file", "");
  f.cert_file = fleet.text_or("cert_file", "");
  f.key_file = fleet.text_or("key_file", "");
  f.keepalive_s = fleet.positive_or("keepalive_s", f.keepalive_s);
  f.state_interval_s = fleet.positive_or("state_interval_s", f.state_interval_s);
  if (!fleet.keys().empty() && !f.enabled()) fleet.fail("broker", "is required when the fleet block is given");
  if (f.enabled()) {
    if (f.broker.rfind("tcp://", 0) != 0 && f.broker.rfind("ssl://", 0) != 0)
      fleet.fail("broker", "must be tcp://host:port or ssl://host:port, got '" + f.broker + "'");
    if (f.serial_number.empty()) fleet.fail("serial_number", "is required with fleet.broker");
    for (const auto& [key, value] : {std::pair{"serial_number", &f.serial_number}, {"manufacturer", &f.manufacturer},
                                     {"interface_name", &f.interface_name}})
      if (value->empty() || value->find_first_of("/$#+") != std::string::npos)
        fleet.fail(key, "'" + *value + "' cannot be an MQTT topic level (empty, or holding '/', '$', '#' or '+')");
    if (f.cert_file.empty() != f.key_file.empty()) fleet.fail("cert_file", "give cert_file and key_file together");
    const bool tls = f.broker.rfind("ssl://", 0) == 0;
    for (const auto& [key, value] : {std::pair{"ca_file", &f.ca_file}, {"cert_file", &f.cert_file}, {"key_file", &f.key_file}})
      if (!value->empty() && !tls) fleet.fail(key, "TLS files need an ssl:// broker");
  }
  const YamlReader jobs = root.child_or_empty("jobs");
  jobs.only_keys({"detect_per_frame_ms", "solve_ms"});
  c.jobs.detect_per_frame_s = jobs.non_negative_or("detect_per_frame_ms", c.jobs.detect_per_frame_s * 1e3) * 1e-3;
  c.jobs.solve_s = jobs.non_negative_or("solve_ms", c.jobs.solve_s * 1e3) * 1e-3;
  const YamlReader loop = root.child_or_empty("loop");
  loop.only_keys({"period_ms", "clock", "stale_after_ms", "progress_timeout_s"});
  c.loop.period_ns = static_cast<std::int64_t>(loop.positive_or("period_ms", 1.0) * 1e6);
  c.loop.progress_timeout_s = loop.positive_or("progress_timeout_s", c.loop.progress_timeout_s);
  const std::string clock = loop.text_or("clock", "virtual");
  if (clock == "virtual") c.loop.clock = ClockKind::kVirtual;
  else if (clock == "real") c.loop.clock = ClockKind::kReal;
  else loop.fail("clock", "must be 'virtual' or 'real', got '" + clock + "'");
  c.loop.stale_after_ns = static_cast<std::int64_t>(loop.positive_or("stale_after_ms", 3.0) * 1e6);

  const YamlReader rt = root.child_or_empty("rt");
  rt.only_keys({"policy", "priority", "cpu", "prefault_stack_kb", "lock_memory"});
  try {
    c.rt.policy = rt::parse_rt_policy(rt.text_or("policy", "best_effort"));
  } catch (const std::invalid_argument& e) {
    rt.fail("policy", e.what());
  }
  c.rt.fifo_priority = static_cast<int>(rt.integer_or("priority", 80));
  c.rt.cpu = static_cast<int>(rt.integer_or("cpu", -1));
  c.rt.prefault_stack_bytes = static_cast<std::size_t>(rt.non_negative_or("prefault_stack_kb", 256) * 1024);
  c.rt.lock_memory = rt.boolean_or("lock_memory", true);

  const YamlReader drivers = root.child_or_empty("drivers");
  drivers.only_keys({"r1", "r1_ft", "r1_gripper", "r2", "r2_gripper", "camera", "base", "instruments"});
  for (const DriverDevice which : kDriverDeviceList) {
    DeviceDriverConfig& d = c.drivers.of(which);
    const char* key = to_string(which);
    d.file = drivers.file();
    d.path = drivers.key_path(key);
    d.params = YAML::Node(YAML::NodeType::Map);
    if (!drivers.has(key)) continue;
    const YamlReader device = drivers.child(key);
    device.only_keys({"type", "peer", "params"});
    d.type = device.text_or("type", "sim");
    const std::string peer = device.text_or("peer", "sim");
    d.peer_given = device.has("peer");
    if (peer == "sim") d.peer = PeerKind::kSim;
    else if (peer == "external") d.peer = PeerKind::kExternal;
    else device.fail("peer", "must be sim or external, got '" + peer + "'");
    if (device.has("params")) {
      const YamlReader params = device.child("params");
      if (!params.node().IsMap()) device.fail("params", "expected a map of the driver's parameters");
      d.params = params.node();
    }
  }

  read_robot(root.child_or_empty("robot"), c.robot);
  read_touch(root.child_or_empty("touch"), c.touch);
  read_insertion(root.child_or_empty("insertion"), c.insertion, c.touch.params.transfer_contact_force_n);
  read_vision(root.child_or_empty("vision"), c.vision);
  // The world's truth belongs to the simulated world's drivers, which parse and check it
  // (drivers/sim/sim_params.cpp); the composition root runs that check at load.
  c.sim.file = root.file();
  c.sim.path = root.key_path("sim");
  c.sim.node = root.has("sim") ? root.node()["sim"] : YAML::Node(YAML::NodeType::Map);
  if (!c.sim.node.IsMap()) root.fail("sim", "expected a map");
  return c;
}
}  // namespace

const char* to_string(PeerKind peer) noexcept { return peer == PeerKind::kSim ? "sim" : "external"; }

const char* to_string(DriverDevice device) noexcept {
  switch (device) {
    case DriverDevice::kR1: return "r1";
    case DriverDevice::kR1Ft: return "r1_ft";
    case DriverDevice::kR1Gripper: return "r1_gripper";
    case DriverDevice::kR2: return "r2";
    case DriverDevice::kR2Gripper: return "r2_gripper";
    case DriverDevice::kCamera: return "camera";
    case DriverDevice::kBase: return "base";
    case DriverDevice::kInstruments: return "instruments";
  }
  return "?";
}

const DeviceDriverConfig& DriverConfig::of(DriverDevice device) const noexcept {
  switch (device) {
    case DriverDevice::kR1: return r1;
    case DriverDevice::kR1Ft: return r1_ft;
    case DriverDevice::kR1Gripper: return r1_gripper;
    case DriverDevice::kR2: return r2;
    case DriverDevice::kR2Gripper: return r2_gripper;
    case DriverDevice::kCamera: return camera;
    case DriverDevice::kBase: return base;
    case DriverDevice::kInstruments: return instruments;
  }
  return r1;  // unreachable: every enumerator is listed
}

Eigen::Isometry3d read_pose(const YamlReader& node, const std::string& key) {
  const YamlReader pose = node.child(key);
  pose.only_keys({"xyz_mm", "rpy_deg"});
  const auto xyz = pose.numbers<3>("xyz_mm");
  const auto rpy = pose.numbers_or<3>("rpy_deg", {0, 0, 0});
  return geometry::make_pose_rpy(xyz[0] * kMm, xyz[1] * kMm, xyz[2] * kMm, geometry::deg_to_rad(rpy[0]),
                                 geometry::deg_to_rad(rpy[1]), geometry::deg_to_rad(rpy[2]));
}

Eigen::Isometry3d load_hand_eye_file(const std::string& path) {
  const YamlReader r = YamlReader::from_file(path);
  r.only_keys({"camera_mount", "method", "views", "translation_residual_mm", "rotation_residual_deg", "seed", "written_by"});
  if (!r.has("camera_mount")) r.fail("camera_mount", "missing: a hand-eye file from `platehand calibrate handeye --write` holds it");
  return read_pose(r, "camera_mount");
}

// One source of defaults, the built-in file: a user file changes exactly the keys it names.
RobotConfig load_robot_config(const std::string& path) {
  return parse(YamlReader::overlay(YamlReader::from_text(default_robot_yaml(), "<built-in robot.yaml>"),
                                   YamlReader::from_file(path)));
}

RobotConfig load_robot_config_text(const std::string& text, const std::string& label) {
  return parse(YamlReader::overlay(YamlReader::from_text(default_robot_yaml(), "<built-in robot.yaml>"),
                                   YamlReader::from_text(text, label)));
}

RobotConfig default_robot_config() { return parse(YamlReader::from_text(default_robot_yaml(), "<built-in robot.yaml>")); }

}  // namespace platehand::config
