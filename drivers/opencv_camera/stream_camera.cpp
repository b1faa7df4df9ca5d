#include "drivers/opencv_camera/stream_camera.hpp"

#include "drivers/opencv_camera/frame_stamp.hpp"

#include <chrono>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace platehand::drivers::opencv_camera {

struct StreamCamera::Capture {
  cv::VideoCapture video;
};

namespace {
std::optional<std::int64_t> stamp_of(const cv::Mat& grey) {
  return read_capture_stamp(std::span<const std::uint8_t>(grey.data, grey.step[0] * grey.rows), grey.cols, grey.rows,
                            static_cast<int>(grey.step[0]));
}

cv::Mat to_grey(const cv::Mat& image) {
  cv::Mat grey;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else image.convertTo(grey, CV_8U);
  return grey;
}

bool open_stream(cv::VideoCapture& video, const StreamCameraConfig& c) {
  const std::vector<int> params = {cv::CAP_PROP_OPEN_TIMEOUT_MSEC, static_cast<int>(c.open_timeout_ms),
                                   cv::CAP_PROP_READ_TIMEOUT_MSEC, static_cast<int>(c.open_timeout_ms)};
  return video.open(c.url, cv::CAP_FFMPEG, params) && video.isOpened();
}
}  // namespace

StreamCamera::StreamCamera(StreamCameraConfig config) : config_(std::move(config)) {}

StreamCamera::~StreamCamera() {
  running_.store(false);
  if (reader_.joinable()) reader_.join();
}

hal::LinkHealth StreamCamera::health() {
  hal::LinkHealth h;
  std::int64_t last = 0;
  {
    const std::lock_guard lock(mutex_);
    last = newest_arrival_ns_;
  }
  h.silent_s = last > 0 ? static_cast<double>(clock_.now_ns() - last) * 1e-9 : 0.0;
  if (!is_active()) {
    h.ok = false;
    h.set_cause("the camera stream is not active");
  } else if (h.silent_s >= kSilentBoundS) {
    h.ok = false;
    h.set_cause("stream " + config_.url + " sent no frame for " + std::to_string(static_cast<int>(h.silent_s)) +
                " s (bound: " + std::to_string(static_cast<int>(kSilentBoundS)) + " s)" + (error().empty() ? "" : ": " + error()));
  }
  return h;
}

std::string StreamCamera::error() const {
  std::lock_guard lock(mutex_);
  return error_;
}

hal::CallbackReturn StreamCamera::on_configure() {
  capture_ = std::make_unique<Capture>();
  if (!open_stream(capture_->video, config_)) {
    std::lock_guard lock(mutex_);
    error_ = "cannot open the MJPEG stream " + config_.url + " (is the camera, or platehand hil, serving it?)";
    return hal::CallbackReturn::kFailure;
  }
  cv::Mat first;
  if (!capture_->video.read(first) || first.empty()) {
    std::lock_guard lock(mutex_);
    error_ = "the stream " + config_.url + " opened but sent no frame";
    return hal::CallbackReturn::kFailure;
  }
  if (first.cols != config_.width || first.rows != config_.height) {
    std::lock_guard lock(mutex_);
    error_ = "the stream " + config_.url + " sends " + std::to_string(first.cols) + "x" + std::to_string(first.rows) +
             " px frames, the params say " + std::to_string(config_.width) + "x" + std::to_string(config_.height);
    return hal::CallbackReturn::kFailure;
  }
  if (config_.embedded_capture_time && !stamp_of(to_grey(first))) {
    std::lock_guard lock(mutex_);
    error_ = "capture_time is embedded but the first frame from " + config_.url +
             " carries no capture stamp in its top rows (is it platehand hil's camera? otherwise use capture_time: arrival)";
    return hal::CallbackReturn::kFailure;
  }
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn StreamCamera::on_activate() {
  running_.store(true);
  reader_ = std::thread([this] { read_loop(); });
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn StreamCamera::on_deactivate() {
  running_.store(false);
  if (reader_.joinable()) reader_.join();
  return hal::CallbackReturn::kSuccess;
}

void StreamCamera::read_loop() {
  cv::Mat image, grey;
  while (running_.load()) {
    if (!capture_->video.isOpened() || !capture_->video.read(image) || image.empty()) {
      {
        std::lock_guard lock(mutex_);
        error_ = "the stream " + config_.url + " broke; reopening";
      }
      capture_->video.release();
      std::this_thread::sleep_for(std::chrono::microseconds(static_cast<std::int64_t>(config_.reconnect_ms * 1e3)));
      if (!running_.load()) break;
      ++reconnects_;
      (void)open_stream(capture_->video, config_);
      continue;
    }
    const std::int64_t arrival = clock_.now_ns();
    grey = to_grey(image);
    std::int64_t stamp = arrival;
    if (config_.embedded_capture_time) {
      if (const std::optional<std::int64_t> captured = stamp_of(grey)) {
        stamp = *captured;
        transfer_ns_.store(arrival - stamp);
        clear_capture_stamp(std::span<std::uint8_t>(grey.data, grey.step[0] * grey.rows), grey.cols, grey.rows,
                            static_cast<int>(grey.step[0]));
      } else {
        ++unstamped_;
      }
    }
    {
      std::lock_guard lock(mutex_);
      cv::swap(newest_, grey);
      newest_stamp_ns_ = stamp;
      newest_arrival_ns_ = arrival;
      ++newest_sequence_;
    }
    ++received_;
    fresh_.notify_all();
  }
}

hal::ReturnType StreamCamera::capture(hal::CameraFrame& frame, std::int64_t timeout_ns) {
  if (!is_active()) return hal::ReturnType::kError;
  const std::int64_t asked_ns = clock_.now_ns();
  std::unique_lock lock(mutex_);
  const bool got = fresh_.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                                   [&] { return newest_arrival_ns_ > asked_ns && !newest_.empty(); });
  if (!got) {
    ++timeouts_;
    return hal::ReturnType::kError;
  }
  newest_.copyTo(delivered_);
  frame.header.sequence = newest_sequence_;
  frame.header.stamp_ns = newest_stamp_ns_;
  frame.intrinsics = intrinsics_;
  frame.width_px = delivered_.cols;
  frame.height_px = delivered_.rows;
  frame.stride_bytes = static_cast<int>(delivered_.step[0]);
  frame.pixels = std::span<const std::uint8_t>(delivered_.data, delivered_.total());
  return hal::ReturnType::kOk;
}

}  // namespace platehand::drivers::opencv_camera
