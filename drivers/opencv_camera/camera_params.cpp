#include "drivers/opencv_camera/camera_params.hpp"

namespace platehand::drivers::opencv_camera {

CameraParams parse_camera_params(const std::string& type, bool peer_given, const config::YamlReader& p) {
  if (peer_given) {
    const std::string path = p.key_path("");
    throw config::ConfigError(p.file(), path.substr(0, path.rfind(".params")) + ".peer",
                              "a " + type + " camera is the device itself; it has no peer");
  }
  CameraParams out;
  if (type == "v4l2") {
    p.only_keys({"device", "width", "height", "fps"});
    out.spec = "v4l2:" + p.text_or("device", "/dev/video0");
  } else {
    p.only_keys({"folder", "width", "height", "fps"});
    out.spec = "images:" + p.text("folder");
  }
  out.width = static_cast<int>(p.integer_or("width", 640));
  out.height = static_cast<int>(p.integer_or("height", 480));
  if (out.width < 16 || out.height < 16 || out.width > 8192 || out.height > 8192)
    p.fail("width", "image size must be within 16..8192 px");
  out.fps = p.positive_or("fps", 30.0);
  return out;
}

}  // namespace platehand::drivers::opencv_camera
