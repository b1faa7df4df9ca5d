#include "drivers/sim/in_process/sim_camera_driver.hpp"

#include "geometry/se3.hpp"

namespace platehand::drivers::sim_camera {

SimCameraDriver::SimCameraDriver(sim::SimWorld& world, std::string dictionary, std::uint64_t seed)
    : world_(world),
      dictionary_(std::move(dictionary)),
      renderer_(camera_params_for(world.params()), seed),
      intrinsics_(world.params().camera) {}

hal::ReturnType SimCameraDriver::capture(hal::CameraFrame& frame, std::int64_t) {
  if (world_.take_lost_frame()) return hal::ReturnType::kError;  // as a real camera's capture timeout
  const sim::CellTruth truth = world_.arm_truth();
  const sim::ArmTruth& r1 = truth.arms[0];
  const geometry::Pose T_world_cam = world_.params().cell.r1.T_world_base *
                                     geometry::make_pose(r1.R_base_tcp_physical, r1.physical_position_base_m) *
                                     world_.params().T_R1tool_cam;
  std::vector<TexturedPlane> planes;
  const auto marker = world_.marker_in_view();
  if (marker && !world_.take_hidden_frame()) {
    // Each instrument's marker as the lab file prints it (its family, else the robot's).
    const std::string& family = marker->family.empty() ? dictionary_ : marker->family;
    const auto key = std::make_pair(family, marker->id);
    auto it = marker_planes_.find(key);
    if (it == marker_planes_.end())
      it = marker_planes_.emplace(key, make_marker_plane(family, marker->id, marker->size_m, geometry::Pose::Identity())).first;
    TexturedPlane plane = it->second;
    plane.T_world_plane = marker->T_world_marker;
    planes.push_back(plane);
  }
  const Eigen::Vector3d v_world = world_.params().cell.r1.T_world_base.linear() * r1.velocity_base_mps;
  renderer_.render(T_world_cam, planes, world_.scene_boxes(), image_, v_world);
  ++frames_;
  frame.header.sequence = frames_;
  frame.header.stamp_ns = truth.t_ns + world_.camera_clock_offset_ns();
  frame.intrinsics = intrinsics_;
  frame.width_px = image_.cols;
  frame.height_px = image_.rows;
  frame.stride_bytes = static_cast<int>(image_.step[0]);
  frame.pixels = std::span<const std::uint8_t>(image_.data, image_.step[0] * static_cast<std::size_t>(image_.rows));
  return hal::ReturnType::kOk;
}

}  // namespace platehand::drivers::sim_camera
