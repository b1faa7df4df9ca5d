#include "drivers/opencv_camera/opencv_camera_entry.hpp"

#include "drivers/opencv_camera/camera_params.hpp"
#include "drivers/opencv_camera/frame_source.hpp"
#include "drivers/opencv_camera/stream_camera.hpp"

namespace platehand::drivers::opencv_camera {

namespace {

using config::DeviceDriverConfig;
using config::DriverDevice;

void check(const DeviceDriverConfig& d, DriverDevice, const config::RobotConfig&) {
  (void)parse_camera_params(d.type, d.peer_given, d.params_reader());
}

std::unique_ptr<hal::CameraInterface> make_camera(const DeviceDriverConfig& d, const BringUpContext& ctx) {
  const CameraParams p = parse_camera_params(d.type, d.peer_given, d.params_reader());
  if (d.type == "stream") {
    StreamCameraConfig sc;
    sc.url = p.spec.substr(std::string("stream:").size());
    sc.width = p.width;
    sc.height = p.height;
    sc.reconnect_ms = p.reconnect_ms;
    sc.embedded_capture_time = p.embedded_capture_time;
    auto stream = std::make_unique<StreamCamera>(sc);
    stream->set_intrinsics(ctx.robot.vision.camera);
    bring_up(*stream, "camera (stream " + sc.url + ")");
    StreamCamera* raw = stream.get();
    if (ctx.report)
      ctx.report->add("camera", [raw, embedded = sc.embedded_capture_time] {
        return nlohmann::json{{"type", "stream"},
                              {"frames_received", raw->frames_received()},
                              {"reconnects", raw->reconnects()},
                              {"capture_timeouts", raw->capture_timeouts()},
                              {"capture_time", embedded ? "embedded" : "arrival"},
                              {"frames_without_stamp", raw->frames_without_stamp()},
                              {"last_transfer_ms", static_cast<double>(raw->last_transfer_ns()) * 1e-6}};
      });
    return stream;
  }
  auto source = make_frame_source(p.spec, p.width, p.height, p.fps);
  source->set_intrinsics(ctx.robot.vision.camera);
  bring_up(*source, "camera (" + d.type + " " + p.spec + ")");
  return source;
}

}  // namespace

const DriverEntry& opencv_camera_entry() {
  static const DriverEntry entry = [] {
    DriverEntry e;
    e.types = {"v4l2", "images", "stream"};
    e.devices = {DriverDevice::kCamera};
    e.check = &check;
    e.make_camera = &make_camera;
    e.frame_source = true;
    return e;
  }();
  return entry;
}

}  // namespace platehand::drivers::opencv_camera
