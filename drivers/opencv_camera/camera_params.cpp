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
  } else if (type == "stream") {
    p.only_keys({"url", "width", "height", "fps", "reconnect_ms", "capture_time"});
    if (!p.has("url")) p.fail("url", "must give the camera's MJPEG stream, http://HOST:PORT/PATH");
    const std::string url = p.text("url");
    if (url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0)
      p.fail("url", "must be an http:// or https:// URL, got '" + url + "'");
    out.spec = "stream:" + url;
    out.reconnect_ms = p.positive_or("reconnect_ms", out.reconnect_ms);
    if (out.reconnect_ms < 10.0 || out.reconnect_ms > 60000.0) p.fail("reconnect_ms", "must be 10..60000 ms");
    const std::string capture_time = p.text_or("capture_time", "arrival");
    if (capture_time != "arrival" && capture_time != "embedded")
      p.fail("capture_time", "must be arrival (stamped when the frame arrives) or embedded (the stamp the camera wrote "
                             "into the frame, as platehand hil does), got '" + capture_time + "'");
    out.embedded_capture_time = capture_time == "embedded";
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
