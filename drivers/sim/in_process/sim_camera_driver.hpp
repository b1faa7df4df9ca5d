#pragma once
// The wrist camera of the simulated world behind hal::CameraInterface: each capture
// renders the world as it really is (the true camera mount on R1's true TCP, the current
// station's instrument and its marker) through the real lens model. Non-RT.
#include <cstdint>
#include <map>

#include <opencv2/core.hpp>

#include "drivers/sim/world/sim_world.hpp"
#include "drivers/sim/render/sim_camera.hpp"
#include "hal/camera.hpp"

namespace platehand::drivers::sim_camera {

class SimCameraDriver final : public hal::CameraInterface {
 public:
  // `dictionary`: the marker family printed on the instruments.
  SimCameraDriver(sim::SimWorld& world, std::string dictionary, std::uint64_t seed);
  hal::ReturnType capture(hal::CameraFrame& frame, std::int64_t timeout_ns) override;
  hal::LinkHealth health() override { return {}; }  // rendered in this process: no link to lose
  std::uint64_t frames() const noexcept { return frames_; }

 private:
  sim::SimWorld& world_;
  std::string dictionary_;
  SimCameraRenderer renderer_;
  hal::CameraIntrinsics intrinsics_;
  std::map<std::pair<std::string, int>, TexturedPlane> marker_planes_;  // per (family, id), at unit pose
  cv::Mat image_;
  std::uint64_t frames_ = 0;
};

}  // namespace platehand::drivers::sim_camera
