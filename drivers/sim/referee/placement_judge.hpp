#pragma once
// Judges a plate placement the way the study scores it (section 4.1): the plate's pose
// relative to the nest pocket, collision with the pocket walls and lip by libccd, and
// the chamfer's lead-in. 1 = seated, 0.5 = minor misalignment (would seat with a nudge),
// 0 = failure. A plate only counts as seated when it was released over the pocket (its
// footprint within the opening plus the chamfer), every bottom corner near the seat's
// height, level (roll and pitch), right side up, and turned no further than the chamfer
// can correct; far beside the nest, dropped from high up, tilted, upside down, pushed
// into the seat or turned round it scores 0. The plate's full pose is judged, not its
// projection: a tilt or a flip shows in no single coordinate of the centre.
// Pure algorithm (own unit test); the sim world uses it, never the controller.
//
// `nest_sensor_reads_seated` is the instrument's plate sensor, a different thing: a
// physical sensor that sees a plate lying flat on the seat, whatever the judge scores.
#include <array>

#include <Eigen/Geometry>

#include "drivers/sim/world/box_contact.hpp"

namespace platehand::drivers::sim {

inline constexpr double kPlateLengthM = 0.12776;  // ANSI/SLAS 1-2004 footprint
inline constexpr double kPlateWidthM = 0.08548;
inline constexpr double kPlateHeightM = 0.01435;

struct NestPocket {
  Eigen::Isometry3d T_world_nest = Eigen::Isometry3d::Identity();  // seat centre, z up, x along the long side
  double pocket_x_m = 0.1288, pocket_y_m = 0.0865;
  double chamfer_m = 0.002;
  double lip_m = 0.003;
  double minor_tolerance_m = 0.0015;  // beyond the chamfer by this much: a nudge would seat it
  // Release height of the plate's bottom above the seat that still seats it; from higher
  // up a plate lands tilted or bounces off the chamfer (assumed: about one chamfer depth
  // plus the lip).
  double release_height_tolerance_m = 0.005;
  // A corner further below the seat than this was pushed into it: the arm drove the plate
  // through the seat (a crash), whatever it now rests on. Arm and finger compliance take
  // up about this much (assumed).
  double max_below_seat_m = 0.0015;
  double max_tilt_rad = 0.0436;  // 2.5 deg of roll or pitch: beyond, a corner lands on the lip
  double max_yaw_rad = 0.1745;  // 10 deg: beyond, the chamfer cannot square it up
  // The plate sensor: every bottom corner within this of the seat height reads seated.
  double sensor_height_tolerance_m = 0.0008;
};

struct PlacementOutcome {
  double score = 0.0;
  double wall_penetration_m = 0.0;  // deepest overlap of the seated plate with a wall (libccd)
  double footprint_excursion_m = 0.0;  // furthest a footprint corner reaches past the pocket edge
  double release_height_m = 0.0;    // plate bottom (at its centre) above the seat at release
  double lowest_corner_m = 0.0;     // the bottom corners' heights above the seat at release
  double highest_corner_m = 0.0;
  double tilt_rad = 0.0;            // the plate's z axis against the seat's (roll and pitch)
  bool upside_down = false;
  const char* reason = "";          // why it is not seated, or 
  double dx_m = 0.0, dy_m = 0.0, dyaw_rad = 0.0;  // plate relative to the pocket centre
  Eigen::Isometry3d T_world_plate_final = Eigen::Isometry3d::Identity();
  const char* label() const noexcept { return score >= 1.0 ? "success" : score > 0.0 ? "minor_misalignment" : "failure"; }
};

// The four walls round the pocket, lip high and 10 mm thick, `outset_m` back from the
// pocket's edge. The judge takes them at the edge (outset 0). The cell's plate meets them
// only past the chamfer and its nudge (outset chamfer + minor tolerance): a plate inside
// that is guided down to the seat, one beyond it lands on the lip.
std::array<OrientedBox, 4> nest_walls(const NestPocket& nest, double outset_m) noexcept;
// The nest's floor: the seat, 10 mm thick, under the pocket and its walls.
OrientedBox nest_floor(const NestPocket& nest, double outset_m) noexcept;

// `T_world_plate_released`: the plate's centre (mid-height) where the gripper let go.
PlacementOutcome judge_placement(const NestPocket& nest, const Eigen::Isometry3d& T_world_plate_released) noexcept;

// The nest's plate sensor, given where the plate came to rest (`T_world_plate_final`):
// seated only when the plate lies flat on the seat within the pocket (every bottom corner
// within sensor_height_tolerance_m of it). A plate on the lip, caught on the chamfer or
// tilted reads not seated. It cannot tell a plate upside down from one right side up.
bool nest_sensor_reads_seated(const NestPocket& nest, const Eigen::Isometry3d& T_world_plate_final) noexcept;

}  // namespace platehand::drivers::sim
