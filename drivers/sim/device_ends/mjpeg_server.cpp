#include "drivers/sim/device_ends/mjpeg_server.hpp"

#include <chrono>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "drivers/opencv_camera/frame_stamp.hpp"
#include "drivers/sim/device_ends/http_listener.hpp"
#include "drivers/sim/in_process/sim_camera_driver.hpp"
#include "rt/clock.hpp"
// Last: <resolv.h> under httplib defines `_res`, which Eigen's headers use as a name.
#include <httplib.h>

namespace platehand::drivers::sim_camera {

namespace {
constexpr const char* kBoundary = "platehandframe";
std::int64_t monotonic_ns() { return rt::MonotonicClock().now_ns(); }
}  // namespace

struct MjpegServer::Server {
  httplib::Server http;
};

MjpegServer::MjpegServer(sim::SimWorld& world, const std::string& dictionary, std::uint64_t seed,
                         const MjpegServerParams& params)
    : world_(world), params_(params), server_(std::make_unique<Server>()) {
  if (params_.fps <= 0.0 || params_.fps > 120.0) throw std::runtime_error("MJPEG server: fps must be in (0, 120]");
  camera_ = std::make_unique<SimCameraDriver>(world_, dictionary, seed);
  if (camera_->configure() != hal::CallbackReturn::kSuccess || camera_->activate() != hal::CallbackReturn::kSuccess)
    throw std::runtime_error("MJPEG server: the simulated camera refused to activate");
  server_->http.Get(params_.path, [this](const httplib::Request&, httplib::Response& res) {
    ++clients_;
    auto next = std::make_shared<std::int64_t>(monotonic_ns());
    res.set_chunked_content_provider(
        std::string("multipart/x-mixed-replace; boundary=") + kBoundary,
        [this, next](std::size_t, httplib::DataSink& sink) {
          if (stopping_.load()) return false;
          const auto period = static_cast<std::int64_t>(1e9 / params_.fps);
          const std::int64_t now = monotonic_ns();
          if (*next > now) std::this_thread::sleep_for(std::chrono::nanoseconds(*next - now));
          *next = std::max(*next + period, monotonic_ns());
          if (monotonic_ns() < freeze_until_ns_.load()) return true;  // frozen: nothing this period
          std::string jpeg;
          std::int64_t stamp = 0;
          if (!render_jpeg(jpeg, stamp)) return false;
          const std::string head = std::string("--") + kBoundary + "\r\nContent-Type: image/jpeg\r\nContent-Length: " +
                                   std::to_string(jpeg.size()) + "\r\nX-Capture-Time-Ns: " + std::to_string(stamp) +
                                   "\r\n\r\n";
          if (!sink.write(head.data(), head.size()) || !sink.write(jpeg.data(), jpeg.size()) || !sink.write("\r\n", 2))
            return false;
          ++frames_sent_;
          return true;
        });
  });
  bound_port_ = sim::listen_in_background(server_->http, params_.bind_address, params_.port, "the MJPEG camera", thread_);
}

MjpegServer::~MjpegServer() {
  stopping_.store(true);
  sim::stop_listening(server_->http, thread_);
}

bool MjpegServer::render_jpeg(std::string& jpeg, std::int64_t& stamp_ns) {
  std::lock_guard lock(render_mutex_);
  hal::CameraFrame frame;
  stamp_ns = monotonic_ns();
  if (camera_->capture(frame, 0) != hal::ReturnType::kOk) return false;
  cv::Mat view = cv::Mat(frame.height_px, frame.width_px, CV_8UC1, const_cast<std::uint8_t*>(frame.pixels.data()),
                         static_cast<std::size_t>(frame.stride_bytes))
                     .clone();
  if (params_.embed_capture_time &&
      !opencv_camera::embed_capture_stamp(std::span<std::uint8_t>(view.data, view.step[0] * view.rows), view.cols,
                                          view.rows, static_cast<int>(view.step[0]), stamp_ns))
    return false;
  std::vector<std::uint8_t> bytes;
  if (!cv::imencode(".jpg", view, bytes, {cv::IMWRITE_JPEG_QUALITY, params_.jpeg_quality})) return false;
  jpeg.assign(bytes.begin(), bytes.end());
  return true;
}

}  // namespace platehand::drivers::sim_camera
