#pragma once
// The two further modes of `platehand eval markers`: --jitter (pose stability over static
// views) and --false-positives (false ids on marker-free frames). Non-RT.
#include <string>

#include "drivers/sim/render/sim_camera.hpp"
#include "geometry/marker/marker_detector.hpp"

namespace platehand::tools {

struct EvalMarkersSetup {
  drivers::sim_camera::SimCameraParams params;
  geometry::marker::DetectorOptions options;
  double size_m = 0.04;
  std::uint64_t seed = 1;
  long frames_per_view = 100;
  bool json = false;
  double print_scale = 1.0;        // the printed marker's size over its nominal one
  std::string profile = "study";   // for the reports
};

// The camera's pose looking at `target` from `eye`, with a roll about the optical axis:
// the viewpoints of every eval markers mode.
geometry::Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target, double roll);

int eval_markers_jitter(const EvalMarkersSetup& setup);
// Exit 0 when no frame gave an id, 1 otherwise. `images_dir`: photos to add as a fourth kind.
int eval_markers_false_positives(const EvalMarkersSetup& setup, long frames, const std::string& images_dir);

}  // namespace platehand::tools
