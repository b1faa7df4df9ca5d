#include "drivers/sim/world/sim_world.hpp"

#include <algorithm>
#include <stdexcept>

#include "geometry/se3.hpp"

namespace platehand::drivers::sim {

namespace {
constexpr double kPlateHalfHeight = 0.5 * kPlateHeightM;
}

SimWorld::SimWorld(const SimWorldParams& params, const config::LabConfig& lab, std::uint64_t seed,
                   const rt::Clock& clock)
    : params_(params), lab_(lab), clock_(clock), rng_(seed * 0xA24BAED4963EE407ULL + 0x9FB21C651E98DF25ULL) {
  SimCellParams cell = params_.cell;
  cell.seed = seed;
  cell.boxes.clear();  // the scene comes from the lab, station by station
  cell_ = std::make_unique<SimCell>(cell);
  cell_->set_plate_grip_error(lab_.plate_grip_error_m);
  for (const auto& i : lab_.instruments) {
    T_map_inst_[i.name] = i.T_map_inst;
    instruments_.emplace(i.name, SimInstrument(i.run_s));
  }
  if (!lab_.stations.empty()) {
    T_map_base_true_ = lab_.stations.front().T_map_waypoint;
    station_ = lab_.stations.front().name;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  push_scene_locked();
}

void SimWorld::push_edit(const SceneEdit& edit) {
  // The RT side drains the ring every cycle; a full ring means it has stopped.
  if (!cell_->edits().push_from_non_rt(edit)) throw std::runtime_error("sim world: the cell's edit ring is full");
}

void SimWorld::push_edit(SceneEdit::Kind kind) {
  SceneEdit e;
  e.kind = kind;
  push_edit(e);
}

void SimWorld::push_plate_pose_locked() {
  SceneEdit p;
  p.kind = SceneEdit::Kind::kPlateAt;
  p.T_world_plate = T_world_map_locked() * T_map_plate_;
  push_edit(p);
}

void SimWorld::push_scene_locked() {
  SceneEdit e;
  e.kind = SceneEdit::Kind::kBoxes;
  boxes_.clear();
  if (!station_.empty()) {
    const auto& inst = lab_.instrument(lab_.station(station_).instrument);
    for (const auto& b : inst.boxes) {
      if (e.box_count == kMaxSceneBoxes) throw std::runtime_error("sim world: instrument " + inst.name + " has over 16 boxes");
      OrientedBox box{T_world_map_locked() * T_map_inst_.at(inst.name) * b.T_inst_box, 0.5 * b.size_m};
      e.boxes[e.box_count++] = box;
      boxes_.push_back(box);
    }
  }
  push_edit(e);
  // The nest's seat and lip, where a carried plate meets them: the lip past the chamfer's lead-in.
  SceneEdit lip;
  lip.kind = SceneEdit::Kind::kNest;
  if (!station_.empty()) {
    const NestPocket nest = nest_locked(lab_.instrument(lab_.station(station_).instrument));
    const double outset = nest.chamfer_m + nest.minor_tolerance_m;
    for (const OrientedBox& wall : nest_walls(nest, outset)) lip.boxes[lip.box_count++] = wall;
    lip.boxes[lip.box_count++] = nest_floor(nest, outset);
  }
  push_edit(lip);
  if (plate_location_.kind == PlateLocation::Kind::kInstrument || plate_location_.kind == PlateLocation::Kind::kFloor) {
    push_plate_pose_locked();
  }
}

NestPocket SimWorld::nest_locked(const config::InstrumentConfig& inst) const {
  NestPocket nest;
  nest.T_world_nest = T_world_map_locked() * T_map_inst_.at(inst.name) * inst.T_inst_handover;
  nest.pocket_x_m = inst.nest.pocket_m.x();
  nest.pocket_y_m = inst.nest.pocket_m.y();
  nest.chamfer_m = inst.nest.chamfer_m;
  nest.lip_m = inst.nest.lip_m;
  return nest;
}

void SimWorld::sync_locked() {
  CellTruth t;
  if (cell_->truth_out().read_from_non_rt(t)) truth_ = t;
  CellEvent ev;
  while (cell_->events().pop_from_non_rt(ev)) {
    if (ev.kind == CellEvent::Kind::kPlateCaptured) {
      plate_location_ = {PlateLocation::Kind::kR2, {}};
      plate_seated_ = false;
      continue;
    }
    // Released: judge it against the nest of the instrument R2 is at.
    PlacementRecord rec;
    rec.t_ns = ev.t_ns;
    if (!station_.empty()) {
      const auto& inst = lab_.instrument(lab_.station(station_).instrument);
      const NestPocket nest = nest_locked(inst);
      rec.instrument = inst.name;
      rec.outcome = judge_placement(nest, ev.T_world_plate);
      plate_location_ = PlateLocation::in(inst.name);
      // The nest's sensor sees where the plate came to rest, not the judge's score.
      plate_seated_ = nest_sensor_reads_seated(nest, rec.outcome.T_world_plate_final);
      T_map_plate_ = T_map_base_true_ * rec.outcome.T_world_plate_final;
    } else {
      rec.outcome.reason = "released away from any instrument";
      plate_location_ = {PlateLocation::Kind::kFloor, {}};
      T_map_plate_ = T_map_base_true_ * ev.T_world_plate;
    }
    placements_.push_back(rec);
    push_plate_pose_locked();
  }
}

void SimWorld::base_arrived(const Eigen::Isometry3d& T_map_base_true, const std::string& station) {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  T_map_base_true_ = T_map_base_true;
  station_ = station;
  push_scene_locked();
}

std::string SimWorld::current_station() {
  std::lock_guard<std::mutex> lock(mutex_);
  return station_;
}

CellTruth SimWorld::arm_truth() {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  return truth_;
}

std::vector<OrientedBox> SimWorld::scene_boxes() {
  std::lock_guard<std::mutex> lock(mutex_);
  return boxes_;
}

std::optional<SimWorld::MarkerInView> SimWorld::marker_in_view() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (station_.empty()) return std::nullopt;
  const auto& inst = lab_.instrument(lab_.station(station_).instrument);
  MarkerInView m;
  m.id = inst.marker_id;
  m.family = inst.marker_family;
  m.size_m = inst.marker_size_m;
  m.T_world_marker = T_world_map_locked() * T_map_inst_.at(inst.name) * inst.T_inst_marker;
  return m;
}

std::int64_t SimWorld::camera_clock_offset_ns() {
  std::lock_guard<std::mutex> lock(mutex_);
  return faults_.camera_clock_offset_ns;
}

bool SimWorld::take_hidden_frame() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (faults_.marker_never_visible) return true;
  if (faults_.hide_marker_frames <= 0) return false;
  --faults_.hide_marker_frames;
  return true;
}

bool SimWorld::take_lost_frame() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (faults_.lost_frames <= 0) return false;
  --faults_.lost_frames;
  return true;
}

bool SimWorld::plate_seated_in(const std::string& instrument) {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  return plate_location_.is_in(instrument) && plate_seated_;
}

void SimWorld::plate_into_bin(const std::string& instrument) {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  if (!plate_location_.is_in(instrument)) return;
  plate_location_ = {};
  plate_seated_ = false;
  push_edit(SceneEdit::Kind::kPlateGone);
}

SimInstrument& SimWorld::instrument_state(const std::string& instrument) {
  const auto it = instruments_.find(instrument);
  if (it == instruments_.end()) throw std::invalid_argument("sim world: no instrument '" + instrument + "'");
  return it->second;
}

Eigen::Isometry3d SimWorld::T_map_base_true() {
  std::lock_guard<std::mutex> lock(mutex_);
  return T_map_base_true_;
}

Eigen::Isometry3d SimWorld::T_map_instrument(const std::string& instrument) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = T_map_inst_.find(instrument);
  if (it == T_map_inst_.end()) throw std::invalid_argument("sim world: no instrument '" + instrument + "'");
  return it->second;
}

void SimWorld::set_instrument_pose(const std::string& instrument, const Eigen::Isometry3d& T_map_inst) {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  if (!T_map_inst_.count(instrument)) throw std::invalid_argument("sim world: no instrument '" + instrument + "'");
  T_map_inst_[instrument] = T_map_inst;
  push_scene_locked();
}

void SimWorld::put_plate_in(const std::string& instrument) {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  const auto& inst = lab_.instrument(instrument);
  plate_location_ = PlateLocation::in(instrument);
  plate_seated_ = true;
  T_map_plate_ = T_map_inst_.at(instrument) * inst.T_inst_handover * Eigen::Translation3d(0, 0, kPlateHalfHeight);
  instruments_.at(instrument).set_state(InstrumentState::kLoaded);
  push_plate_pose_locked();
}

void SimWorld::put_plate_in_r2() {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  plate_location_ = {PlateLocation::Kind::kR2, {}};
  plate_seated_ = false;
  push_edit(SceneEdit::Kind::kPlateIntoR2);
}

void SimWorld::remove_plate() {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  if (plate_location_.kind == PlateLocation::Kind::kInstrument && instruments_.count(plate_location_.instrument))
    instruments_.at(plate_location_.instrument).set_state(InstrumentState::kIdle);
  plate_location_ = {};
  plate_seated_ = false;
  push_edit(SceneEdit::Kind::kPlateGone);
}

std::string PlateLocation::text() const {
  switch (kind) {
    case Kind::kNowhere: return "";
    case Kind::kInstrument: return instrument;
    case Kind::kR2: return "R2";
    case Kind::kFloor: return "floor";
  }
  return "";
}

PlateLocation SimWorld::plate_location() {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  return plate_location_;
}

std::vector<PlacementRecord> SimWorld::placements() {
  std::lock_guard<std::mutex> lock(mutex_);
  sync_locked();
  return placements_;
}

void SimWorld::place_debris_before(const Eigen::Vector3d& point_world, const Eigen::Vector3d& normal_world) {
  std::lock_guard<std::mutex> lock(mutex_);
  const Eigen::Vector3d n = normal_world.normalized();
  OrientedBox debris;
  debris.half_extents_m = Eigen::Vector3d(0.004, 0.004, 0.0005);
  Eigen::Matrix3d R;
  R.col(2) = n;
  R.col(0) = n.unitOrthogonal();
  R.col(1) = R.col(2).cross(R.col(0));
  double depth = 0.0;  // how far the planned point lies inside the real instrument
  for (const OrientedBox& b : boxes_) depth = std::max(depth, -signed_distance_to_box(b, point_world));
  debris.T_world_box = geometry::make_pose(R, point_world + n * (0.0035 - depth));
  SceneEdit e;
  e.kind = SceneEdit::Kind::kObstacle;
  e.obstacle = debris;
  push_edit(e);
}

void SimWorld::drop_probe_tool() {
  std::lock_guard<std::mutex> lock(mutex_);
  push_edit(SceneEdit::Kind::kDropTool);
}

void SimWorld::clear_debris() {
  std::lock_guard<std::mutex> lock(mutex_);
  push_edit(SceneEdit::Kind::kClearObstacle);
}

}  // namespace platehand::drivers::sim
