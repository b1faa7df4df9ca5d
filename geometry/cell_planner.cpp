#include "geometry/cell_planner.hpp"

#include <algorithm>
#include <array>
#include <limits>

#include <ccd/ccd.h>

namespace platehand::geometry {

namespace {

// A convex point set (box corners, possibly two copies of them for a sweep), grown by a
// radius: libccd reaches it through its support function only.
struct Hull {
  std::array<Eigen::Vector3d, 16> points;
  int count = 0;
  double radius = 0.0;
};

void add_corners(Hull& h, const Eigen::Isometry3d& T, const Eigen::Vector3d& half) {
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d c((i & 1) ? half.x() : -half.x(), (i & 2) ? half.y() : -half.y(), (i & 4) ? half.z() : -half.z());
    h.points[static_cast<std::size_t>(h.count++)] = T * c;
  }
}

void hull_support(const void* obj, const ccd_vec3_t* dir, ccd_vec3_t* out) {
  const Hull& h = *static_cast<const Hull*>(obj);
  const Eigen::Vector3d d(ccdVec3X(dir), ccdVec3Y(dir), ccdVec3Z(dir));
  int best = 0;
  double best_dot = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < h.count; ++i) {
    const double v = d.dot(h.points[static_cast<std::size_t>(i)]);
    if (v > best_dot) {
      best_dot = v;
      best = i;
    }
  }
  Eigen::Vector3d p = h.points[static_cast<std::size_t>(best)];
  const double n = d.norm();
  if (h.radius > 0.0 && n > 0.0) p += d * (h.radius / n);
  ccdVec3Set(out, p.x(), p.y(), p.z());
}

bool intersect(const Hull& a, const Hull& b) {
  ccd_t ccd;
  CCD_INIT(&ccd);
  ccd.support1 = hull_support;
  ccd.support2 = hull_support;
  ccd.max_iterations = 100;
  return ccdGJKIntersect(&a, &b, &ccd) != 0;
}

Eigen::Isometry3d at_height(const Eigen::Isometry3d& T, double z, const Eigen::Matrix3d& R) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.linear() = R;
  out.translation() = T.translation();
  out.translation().z() = z;
  return out;
}

}  // namespace

void CellPlanner::add_box(CellBox box) { boxes_.push_back(std::move(box)); }

void CellPlanner::add_arm(const std::string& name, const ArmBody& body, const Eigen::Isometry3d& T_world_tcp) {
  for (const BodyPart& p : body.parts) boxes_.push_back(CellBox{name, T_world_tcp * p.T_tcp_part, p.half_extents_m});
}

double CellPlanner::top_z() const noexcept {
  double top = -std::numeric_limits<double>::infinity();
  for (const CellBox& b : boxes_) top = std::max(top, b.T_world_box.translation().z() + (b.T_world_box.linear().cwiseAbs() * b.half_extents_m).z());
  return top;
}

SegmentCheck CellPlanner::check_segment(const ArmBody& body, const Eigen::Isometry3d& T_world_tcp_a,
                                        const Eigen::Isometry3d& T_world_tcp_b) const {
  SegmentCheck out;
  for (const BodyPart& part : body.parts) {
    Hull swept;
    add_corners(swept, T_world_tcp_a * part.T_tcp_part, part.half_extents_m);
    add_corners(swept, T_world_tcp_b * part.T_tcp_part, part.half_extents_m);
    swept.radius = clearance_m_;
    for (const CellBox& b : boxes_) {
      Hull obstacle;
      add_corners(obstacle, b.T_world_box, b.half_extents_m);
      ++out.checks;
      if (intersect(swept, obstacle)) {
        out.clear = false;
        out.blocked_by = b.name;
        return out;
      }
    }
  }
  return out;
}

PlannedPath CellPlanner::plan(const ArmBody& body, const Eigen::Isometry3d& start, const Eigen::Isometry3d& goal,
                              double transfer_z_m, double max_z_m, double step_m) const {
  PlannedPath out;
  // An arm may start where an obstacle's grown volume already reaches it (R1 just after a
  // touch, beside the face; an instrument a few mm off its believed pose). Its first leg
  // may leave those obstacles, and must end clear of them; every later leg checks all.
  CellPlanner without_start_overlaps(clearance_m_);
  std::vector<const CellBox*> overlapping;
  for (const CellBox& b : boxes_) {
    CellPlanner one(clearance_m_);
    one.add_box(b);
    const SegmentCheck here = one.check_segment(body, start, start);
    out.checks += here.checks;
    if (here.clear) without_start_overlaps.add_box(b);
    else overlapping.push_back(&b);
  }
  auto legs_clear = [&](const std::vector<Eigen::Isometry3d>& path) {
    Eigen::Isometry3d from = start;
    for (std::size_t i = 0; i < path.size(); ++i) {
      const Eigen::Isometry3d& to = path[i];
      SegmentCheck c = (i == 0 ? without_start_overlaps : *this).check_segment(body, from, to);
      for (std::size_t k = 0; i == 0 && c.clear && k < overlapping.size(); ++k) {
        CellPlanner one(clearance_m_);
        one.add_box(*overlapping[k]);
        c = one.check_segment(body, to, to);  // the first leg ends outside what it started in
        out.checks += c.checks;
      }
      out.checks += c.checks;
      if (!c.clear) {
        out.blocked_by = c.blocked_by;
        return false;
      }
      from = to;
    }
    return true;
  };
  const double start_z = start.translation().z(), goal_z = goal.translation().z();
  if (start_z >= transfer_z_m && goal_z >= transfer_z_m && legs_clear({goal})) {
    out.ok = true;
    out.waypoints = {goal};
    return out;
  }
  for (double z = transfer_z_m; z <= max_z_m + 1e-9; z += step_m) {
    // Up (turning to the goal's orientation), across, down: each at least as high as it is.
    std::vector<Eigen::Isometry3d> path{at_height(start, std::max(start_z, z), goal.linear()),
                                        at_height(goal, std::max(goal_z, z), goal.linear()), goal};
    if (legs_clear(path)) {
      out.ok = true;
      out.waypoints = std::move(path);
      out.transfer_z_m = z;
      out.blocked_by.clear();
      return out;
    }
  }
  return out;
}

}  // namespace platehand::geometry
