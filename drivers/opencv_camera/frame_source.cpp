#include "drivers/opencv_camera/frame_source.hpp"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace platehand::drivers::opencv_camera {

hal::ReturnType FrameSource::capture(hal::CameraFrame& frame, std::int64_t) {
  if (!is_active()) return hal::ReturnType::kError;
  cv::Mat image;
  const hal::ReturnType r = grab(image, name_);
  if (r == hal::ReturnType::kDeactivate) return r;  // the end of a recording: not a fault
  if (r != hal::ReturnType::kOk || image.empty()) {
    ++failed_in_a_row_;
    return hal::ReturnType::kError;
  }
  failed_in_a_row_ = 0;
  if (image.channels() == 3) cv::cvtColor(image, grey_, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4) cv::cvtColor(image, grey_, cv::COLOR_BGRA2GRAY);
  else image.convertTo(grey_, CV_8U);
  if (!grey_.isContinuous()) grey_ = grey_.clone();
  frame.header.sequence = ++sequence_;
  frame.header.stamp_ns = clock_.now_ns();
  frame.intrinsics = intrinsics_;
  frame.width_px = grey_.cols;
  frame.height_px = grey_.rows;
  frame.stride_bytes = static_cast<int>(grey_.step[0]);
  frame.pixels = std::span<const std::uint8_t>(grey_.data, grey_.total());
  return hal::ReturnType::kOk;
}

hal::LinkHealth FrameSource::health() {
  hal::LinkHealth h;
  h.failed_requests_in_a_row = static_cast<std::uint32_t>(failed_in_a_row_);
  if (!is_active()) {
    h.ok = false;
    h.set_cause("the camera is not active");
  } else if (failed_in_a_row_ >= kMaxFailedCaptures) {
    h.ok = false;
    h.set_cause(std::to_string(failed_in_a_row_) + " captures failed in a row (bound: " + std::to_string(kMaxFailedCaptures) + ")");
  }
  return h;
}

hal::CallbackReturn VideoCaptureCamera::on_configure() {
  if (config_.is_device) {
    if (!std::filesystem::exists(config_.device_or_file)) {
      error_ = "camera device " + config_.device_or_file + " does not exist (is the camera plugged in? see `ls /dev/video*`)";
      return hal::CallbackReturn::kFailure;
    }
    capture_.open(config_.device_or_file, cv::CAP_V4L2);
    if (capture_.isOpened()) {
      capture_.set(cv::CAP_PROP_FRAME_WIDTH, config_.width);
      capture_.set(cv::CAP_PROP_FRAME_HEIGHT, config_.height);
      capture_.set(cv::CAP_PROP_FPS, config_.fps);
    }
  } else {
    if (!std::filesystem::is_regular_file(config_.device_or_file)) {
      error_ = "video file " + config_.device_or_file + " does not exist";
      return hal::CallbackReturn::kFailure;
    }
    capture_.open(config_.device_or_file);
  }
  if (!capture_.isOpened()) {
    error_ = "OpenCV could not open " + config_.device_or_file;
    return hal::CallbackReturn::kFailure;
  }
  return hal::CallbackReturn::kSuccess;
}

hal::ReturnType VideoCaptureCamera::grab(cv::Mat& image, std::string& name) {
  if (!capture_.read(image) || image.empty()) return config_.is_device ? hal::ReturnType::kError : hal::ReturnType::kDeactivate;
  name = std::to_string(index_++);
  return hal::ReturnType::kOk;
}

hal::CallbackReturn ImageFolderCamera::on_configure() {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(folder_, ec)) {
    error_ = "image folder " + folder_ + " does not exist";
    return hal::CallbackReturn::kFailure;
  }
  for (const auto& e : fs::directory_iterator(folder_)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".pgm" ||
                                ext == ".tif" || ext == ".tiff"))
      files_.push_back(e.path().string());
  }
  std::sort(files_.begin(), files_.end());
  if (files_.empty()) {
    error_ = "image folder " + folder_ + " has no .png/.jpg/.bmp/.pgm/.tif images";
    return hal::CallbackReturn::kFailure;
  }
  return hal::CallbackReturn::kSuccess;
}

hal::ReturnType ImageFolderCamera::grab(cv::Mat& image, std::string& name) {
  while (next_ < files_.size()) {
    const std::string& path = files_[next_++];
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
    name = std::filesystem::path(path).filename().string();
    if (!image.empty()) return hal::ReturnType::kOk;
    error_ = "unreadable image " + path;
    unreadable_.push_back(name);
  }
  return hal::ReturnType::kDeactivate;
}

std::unique_ptr<FrameSource> make_frame_source(const std::string& spec, int width, int height, double fps) {
  const auto colon = spec.find(':');
  if (colon == std::string::npos)
    throw std::invalid_argument("--source must be images:DIR, video:FILE or v4l2:/dev/videoN, got '" + spec + "'");
  const std::string kind = spec.substr(0, colon), where = spec.substr(colon + 1);
  if (where.empty()) throw std::invalid_argument("--source " + kind + ": missing path");
  if (kind == "images") return std::make_unique<ImageFolderCamera>(where);
  if (kind == "video") return std::make_unique<VideoCaptureCamera>(VideoCaptureConfig{where, width, height, fps, false});
  if (kind == "v4l2") return std::make_unique<VideoCaptureCamera>(VideoCaptureConfig{where, width, height, fps, true});
  throw std::invalid_argument("--source kind must be images, video or v4l2, got '" + kind + "'");
}

}  // namespace platehand::drivers::opencv_camera
