#pragma once
// Camera frame sources through OpenCV: a USB/V4L2 camera or a video file (VideoCapture),
// and a folder of images (replaying recordings). Each is a hal::CameraInterface; all are
// non-RT and deliver 8-bit grey frames.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "hal/camera.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::opencv_camera {

class FrameSource : public hal::CameraInterface {
 public:
  // Non-RT. Next frame; ReturnType::kDeactivate at the end of a file or folder.
  hal::ReturnType capture(hal::CameraFrame& frame, std::int64_t timeout_ns) override;
  // Frames come on demand: faulted after kMaxFailedCaptures failed captures in a row.
  hal::LinkHealth health() override;
  static constexpr int kMaxFailedCaptures = 3;
  // The same frame as a cv::Mat (valid until the next capture) and its name.
  const cv::Mat& last_image() const noexcept { return grey_; }
  const std::string& last_name() const noexcept { return name_; }
  void set_intrinsics(const hal::CameraIntrinsics& intrinsics) noexcept { intrinsics_ = intrinsics; }

 protected:
  virtual hal::ReturnType grab(cv::Mat& bgr_or_grey, std::string& name) = 0;

 private:
  rt::MonotonicClock clock_;
  cv::Mat grey_;
  std::string name_;
  std::uint64_t sequence_ = 0;
  int failed_in_a_row_ = 0;
  hal::CameraIntrinsics intrinsics_;
};

struct VideoCaptureConfig {
  std::string device_or_file;  // "/dev/video0" or a video file path
  int width = 640, height = 480;
  double fps = 30.0;
  bool is_device = true;
};

class VideoCaptureCamera final : public FrameSource {
 public:
  explicit VideoCaptureCamera(VideoCaptureConfig config) : config_(std::move(config)) {}
  std::string error() const { return error_; }
  std::string last_error() const override { return error_; }

 protected:
  hal::CallbackReturn on_configure() override;  // opens; a missing device fails with error()
  hal::ReturnType grab(cv::Mat& image, std::string& name) override;

 private:
  VideoCaptureConfig config_;
  cv::VideoCapture capture_;
  std::string error_;
  std::uint64_t index_ = 0;
};

class ImageFolderCamera final : public FrameSource {
 public:
  explicit ImageFolderCamera(std::string folder) : folder_(std::move(folder)) {}
  std::string error() const { return error_; }
  std::string last_error() const override { return error_; }
  std::size_t size() const noexcept { return files_.size(); }
  // The images skipped because they did not decode, by file name.
  const std::vector<std::string>& unreadable() const noexcept { return unreadable_; }

 protected:
  hal::CallbackReturn on_configure() override;  // lists *.png/*.jpg/*.bmp/*.pgm sorted by name
  hal::ReturnType grab(cv::Mat& image, std::string& name) override;

 private:
  std::string folder_;
  std::vector<std::string> files_;
  std::size_t next_ = 0;
  std::string error_;
  std::vector<std::string> unreadable_;
};

// "images:DIR", "video:FILE", "v4l2:/dev/videoN" -> an unconfigured source.
// Throws std::invalid_argument naming the problem.
std::unique_ptr<FrameSource> make_frame_source(const std::string& spec, int width = 640, int height = 480,
                                               double fps = 30.0);

}  // namespace platehand::drivers::opencv_camera
