#include "drivers/sim/referee/placement_judge.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "drivers/sim/world/box_contact.hpp"
#include "geometry/se3.hpp"

namespace platehand::drivers::sim {

namespace {
// Heights above the seat of the plate's four bottom corners (z = -H/2 in its own frame;
// +H/2, its top face, when it lies upside down).
void bottom_corner_heights(const Eigen::Isometry3d& T_nest_plate, double& lowest, double& highest) noexcept {
  const double face_z = T_nest_plate.linear()(2, 2) < 0.0 ? 0.5 * kPlateHeightM : -0.5 * kPlateHeightM;
  lowest = std::numeric_limits<double>::infinity();
  highest = -lowest;
  for (const double sx : {-0.5, 0.5})
    for (const double sy : {-0.5, 0.5}) {
      const double z = (T_nest_plate * Eigen::Vector3d(sx * kPlateLengthM, sy * kPlateWidthM, face_z)).z();
      lowest = std::min(lowest, z);
      highest = std::max(highest, z);
    }
}
}  // namespace

std::array<OrientedBox, 4> nest_walls(const NestPocket& nest, double outset_m) noexcept {
  const double t = 0.01, hx = 0.5 * nest.pocket_x_m + outset_m, hy = 0.5 * nest.pocket_y_m + outset_m, hz = 0.5 * nest.lip_m;
  const Eigen::Vector3d centres[4] = {{hx + t / 2, 0, hz}, {-hx - t / 2, 0, hz}, {0, hy + t / 2, hz}, {0, -hy - t / 2, hz}};
  const Eigen::Vector3d halves[4] = {{t / 2, hy + t, hz}, {t / 2, hy + t, hz}, {hx + t, t / 2, hz}, {hx + t, t / 2, hz}};
  std::array<OrientedBox, 4> walls;
  for (int i = 0; i < 4; ++i) walls[static_cast<std::size_t>(i)] = {nest.T_world_nest * Eigen::Translation3d(centres[i]), halves[i]};
  return walls;
}

OrientedBox nest_floor(const NestPocket& nest, double outset_m) noexcept {
  const double t = 0.01;
  return {nest.T_world_nest * Eigen::Translation3d(0, 0, -t / 2),
          Eigen::Vector3d(0.5 * nest.pocket_x_m + outset_m + t, 0.5 * nest.pocket_y_m + outset_m + t, t / 2)};
}

PlacementOutcome judge_placement(const NestPocket& nest, const Eigen::Isometry3d& T_world_plate) noexcept {
  PlacementOutcome out;
  const Eigen::Isometry3d T_nest_plate = nest.T_world_nest.inverse() * T_world_plate;
  out.dx_m = T_nest_plate.translation().x();
  out.dy_m = T_nest_plate.translation().y();
  const Eigen::Vector3d x = T_nest_plate.linear().col(0);
  const Eigen::Vector3d z = T_nest_plate.linear().col(2);
  out.dyaw_rad = std::atan2(x.y(), x.x());
  out.tilt_rad = std::acos(std::clamp(z.z(), -1.0, 1.0));
  out.upside_down = z.z() < 0.0;
  bottom_corner_heights(T_nest_plate, out.lowest_corner_m, out.highest_corner_m);
  // The plate as it would sit if lowered onto the seat: same x, y and yaw, bottom on the seat.
  Eigen::Isometry3d seated = Eigen::Isometry3d::Identity();
  seated.linear() = Eigen::AngleAxisd(out.dyaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  seated.translation() = Eigen::Vector3d(out.dx_m, out.dy_m, 0.5 * kPlateHeightM);
  OrientedBox plate{nest.T_world_nest * seated, Eigen::Vector3d(kPlateLengthM, kPlateWidthM, kPlateHeightM) * 0.5};
  // Four walls around the pocket, lip high (the chamfer is judged as a lead-in below).
  for (const OrientedBox& wall : nest_walls(nest, 0.0))
    out.wall_penetration_m = std::max(out.wall_penetration_m, box_box_penetration(plate, wall));
  const double hx = 0.5 * nest.pocket_x_m, hy = 0.5 * nest.pocket_y_m;
  const Eigen::Isometry3d seated_world = nest.T_world_nest * seated;
  // Released over the pocket? The footprint's corners against the opening.
  const Eigen::Matrix2d R = Eigen::Rotation2Dd(out.dyaw_rad).toRotationMatrix();
  for (const double sx : {-1.0, 1.0})
    for (const double sy : {-1.0, 1.0}) {
      const Eigen::Vector2d c = Eigen::Vector2d(out.dx_m, out.dy_m) + R * Eigen::Vector2d(sx * 0.5 * kPlateLengthM, sy * 0.5 * kPlateWidthM);
      out.footprint_excursion_m = std::max({out.footprint_excursion_m, std::abs(c.x()) - hx, std::abs(c.y()) - hy});
    }
  out.release_height_m = T_nest_plate.translation().z() - 0.5 * kPlateHeightM;
  const bool off_the_pocket = out.footprint_excursion_m > nest.chamfer_m + nest.minor_tolerance_m;
  const bool released_high = out.highest_corner_m > nest.release_height_tolerance_m;
  const bool pushed_into_seat = out.lowest_corner_m < -nest.max_below_seat_m;
  const bool tilted = out.tilt_rad > nest.max_tilt_rad;
  const bool turned = std::abs(out.dyaw_rad) > nest.max_yaw_rad;
  if (out.upside_down || tilted || off_the_pocket || released_high || pushed_into_seat || turned) {
    out.score = 0.0;
    out.reason = out.upside_down   ? "upside down"
                 : tilted          ? "tilted in roll or pitch further than the pocket takes"
                 : turned          ? "turned further than the chamfer corrects"
                 : off_the_pocket  ? "footprint past the pocket edge and its chamfer"
                 : released_high   ? "released too high above the seat"
                                   : "pushed into the seat (a corner below it: over-inserted)";
    const bool over_the_nest = out.footprint_excursion_m < 0.5 * kPlateWidthM && !released_high;
    if (out.upside_down && over_the_nest) {
      // It lies flat in the pocket, face down.
      out.T_world_plate_final = seated_world * Eigen::AngleAxisd(geometry::kPi, Eigen::Vector3d::UnitX());
    } else if (pushed_into_seat && !tilted && !turned && !off_the_pocket) {
      out.T_world_plate_final = seated_world;  // driven through to the seat: it rests there, crushed or not
    } else {
      // Over the nest it comes to rest on the lip; far off it stays where it was let go.
      out.T_world_plate_final = over_the_nest ? seated_world * Eigen::Translation3d(0, 0, nest.lip_m) : T_world_plate;
    }
    return out;
  }
  if (out.footprint_excursion_m > nest.chamfer_m) {
    out.score = 0.5;
    out.reason = "caught on the chamfer edge";
    out.T_world_plate_final = seated_world * Eigen::Translation3d(0, 0, nest.lip_m * 0.5) *
                              Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX());
    return out;
  }
  if (out.wall_penetration_m <= 1e-9) {
    out.score = 1.0;
    out.T_world_plate_final = seated_world;
  } else if (out.wall_penetration_m <= nest.chamfer_m) {
    // The chamfer guides it in: it slides to the nearest seated position.
    out.score = 1.0;
    Eigen::Isometry3d centred = Eigen::Isometry3d::Identity();
    centred.translation().z() = 0.5 * kPlateHeightM;
    out.T_world_plate_final = nest.T_world_nest * centred;
  } else if (out.wall_penetration_m <= nest.chamfer_m + nest.minor_tolerance_m) {
    out.score = 0.5;  // caught on the chamfer edge, tilted: a nudge would seat it
    out.reason = "caught on the chamfer edge";
    out.T_world_plate_final = seated_world * Eigen::Translation3d(0, 0, nest.lip_m * 0.5) *
                              Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX());
  } else {
    out.score = 0.0;  // rests on the lip, where the physics put it
    out.reason = "rests on the lip";
    out.T_world_plate_final = seated_world * Eigen::Translation3d(0, 0, nest.lip_m);
  }
  return out;
}

bool nest_sensor_reads_seated(const NestPocket& nest, const Eigen::Isometry3d& T_world_plate_final) noexcept {
  const Eigen::Isometry3d T_nest_plate = nest.T_world_nest.inverse() * T_world_plate_final;
  double lowest = 0.0, highest = 0.0;
  bottom_corner_heights(T_nest_plate, lowest, highest);
  const double tol = nest.sensor_height_tolerance_m;
  const bool flat_on_the_seat = std::abs(lowest) <= tol && std::abs(highest) <= tol;
  const bool in_the_pocket = std::abs(T_nest_plate.translation().x()) <= 0.5 * nest.pocket_x_m &&
                             std::abs(T_nest_plate.translation().y()) <= 0.5 * nest.pocket_y_m;
  return flat_on_the_seat && in_the_pocket;
}

}  // namespace platehand::drivers::sim
