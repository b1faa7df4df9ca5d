#pragma once
// A camera driver's params in robot.yaml (drivers.camera.params), parsed and checked by
// the driver itself. Throws config::ConfigError naming the key. Non-RT.
#include <string>

#include "config/yaml_reader.hpp"

namespace platehand::drivers::opencv_camera {

struct CameraParams {
  std::string spec;  // "v4l2:DEVICE" or "images:FOLDER" (make_frame_source), or "stream:URL" (StreamCamera)
  int width = 640, height = 480;
  double fps = 30.0;
  double reconnect_ms = 500.0;  // stream only
  bool embedded_capture_time = false;  // stream only: `capture_time: embedded` (frame_stamp.hpp)
};

// `type`: v4l2 (params device [/dev/video0], width, height, fps), images (folder, ...) or
// stream (url, width, height, fps, reconnect_ms, capture_time [arrival | embedded]).
CameraParams parse_camera_params(const std::string& type, bool peer_given, const config::YamlReader& params);

}  // namespace platehand::drivers::opencv_camera
