#pragma once
// A camera driver's params in robot.yaml (drivers.camera.params), parsed and checked by
// the driver itself. Throws config::ConfigError naming the key. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"

namespace platehand::drivers::opencv_camera {

struct CameraParams {
  std::string spec;  // for make_frame_source: "v4l2:DEVICE" or "images:FOLDER"
  int width = 640, height = 480;
  double fps = 30.0;
};

// `type`: v4l2 (params device [/dev/video0], width, height, fps) or images (folder, ...).
CameraParams parse_camera_params(const std::string& type, bool peer_given, const config::YamlReader& params);

}  // namespace platehand::drivers::opencv_camera
