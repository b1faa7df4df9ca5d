#pragma once
// Collision checks for the arms' transfer moves, before a move is sent: what an arm
// carries (R1's probe tool and camera, R2's gripper and the plate it holds) swept along a
// straight segment, against the cell's known geometry (the instrument's boxes at their
// believed or localised pose, the other arm where it stands), with libccd's GJK. A
// segment that meets something is planned again over a transfer height (up, across,
// down), raised step by step; when no height clears, the motion is refused naming what
// blocks it. Non-RT (the executor plans each motion on its own thread).
//
// The swept volume of a part moving from pose A to pose B is taken as the convex hull of
// its two copies: exact for the moves' straight translations, and the orientation change
// along one leg is small (a few degrees) next to the clearance.
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace platehand::geometry {

struct CellBox {
  std::string name;
  Eigen::Isometry3d T_world_box = Eigen::Isometry3d::Identity();  // centre and axes
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();
};

// A box-shaped part of what an arm carries, in its TCP frame.
struct BodyPart {
  Eigen::Isometry3d T_tcp_part = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Zero();
};
struct ArmBody {
  std::vector<BodyPart> parts;
};

struct SegmentCheck {
  bool clear = true;
  std::string blocked_by;  // the first obstacle met
  int checks = 0;          // GJK queries made
};

struct PlannedPath {
  bool ok = false;
  std::vector<Eigen::Isometry3d> waypoints;  // world TCP poses, ending at the goal
  std::string blocked_by;                    // !ok: what no tried height clears
  int checks = 0;
  double transfer_z_m = 0.0;                 // the height used (when it went over)
};

class CellPlanner {
 public:
  // Every obstacle is grown by `clearance_m` (the check keeps that far from it).
  // 2 mm: a touch's standoff is 8 mm from the face, the probe's 5 mm radius plus this.
  explicit CellPlanner(double clearance_m = 0.002) : clearance_m_(clearance_m) {}

  void add_box(CellBox box);
  // The other arm's body at its pose, as named obstacles ("R2 (gripper)", ...).
  void add_arm(const std::string& name, const ArmBody& body, const Eigen::Isometry3d& T_world_tcp);
  const std::vector<CellBox>& obstacles() const noexcept { return boxes_; }
  // The highest obstacle top (world z); -inf without obstacles.
  double top_z() const noexcept;

  SegmentCheck check_segment(const ArmBody& body, const Eigen::Isometry3d& T_world_tcp_a,
                             const Eigen::Isometry3d& T_world_tcp_b) const;

  // From `start` to `goal` (world TCP poses). Candidates in order: the straight segment
  // when both ends are at or above `transfer_z_m`; otherwise up to that height, across
  // and down (orientation changes on the way up). Then the same over heights raised by
  // `step_m` up to `max_z_m`. The first whose every leg is clear is the plan. Obstacles the
  // body already overlaps at `start` are left out of the first leg only, which must end
  // clear of them (the way out of where a touch left the arm).
  PlannedPath plan(const ArmBody& body, const Eigen::Isometry3d& start, const Eigen::Isometry3d& goal, double transfer_z_m,
                   double max_z_m, double step_m = 0.05) const;

 private:
  double clearance_m_;
  std::vector<CellBox> boxes_;
};

}  // namespace platehand::geometry
