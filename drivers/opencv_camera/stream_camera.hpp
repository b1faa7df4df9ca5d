#pragma once
// An IP camera's MJPEG-over-HTTP stream (multipart/x-mixed-replace) through OpenCV's
// VideoCapture (FFmpeg backend), as `drivers.camera: {type: stream}`. Non-RT.
//
// A reader thread reads the stream continuously and keeps only the newest frame: the
// stream is live, and a frame left queued in the socket while nobody asked would show
// the arm where it was seconds ago. capture() waits for a frame that arrived after the
// call began (the executor captures once R1 has settled), stamped with its arrival on
// CLOCK_MONOTONIC. VideoCapture does not surface the parts' headers, so a capture time
// the server sends there (X-Capture-Time-Ns from `platehand hil`) is not used; the
// arrival stamp is late by the encode and transfer time, a few ms on a LAN.
// A broken stream is reopened every `reconnect_ms`; frames lost meanwhile are counted.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include <opencv2/core.hpp>

#include "hal/camera.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::opencv_camera {

struct StreamCameraConfig {
  std::string url;            // http://HOST:PORT/PATH
  int width = 640, height = 480;
  double reconnect_ms = 500.0;
  double open_timeout_ms = 3000.0;
};

class StreamCamera final : public hal::CameraInterface {
 public:
  explicit StreamCamera(StreamCameraConfig config);
  ~StreamCamera() override;
  // kOk with the newest frame that arrived after the call began; kError after the timeout.
  hal::ReturnType capture(hal::CameraFrame& frame, std::int64_t timeout_ns) override;
  void set_intrinsics(const hal::CameraIntrinsics& intrinsics) noexcept { intrinsics_ = intrinsics; }
  std::string error() const;
  std::uint64_t frames_received() const noexcept { return received_.load(); }
  std::uint64_t reconnects() const noexcept { return reconnects_.load(); }
  std::uint64_t capture_timeouts() const noexcept { return timeouts_.load(); }

 private:
  hal::CallbackReturn on_configure() override;   // opens the stream and waits for a first frame
  hal::CallbackReturn on_activate() override;    // starts the reader thread
  hal::CallbackReturn on_deactivate() override;  // stops it
  void read_loop();

  StreamCameraConfig config_;
  hal::CameraIntrinsics intrinsics_;
  rt::MonotonicClock clock_;
  std::thread reader_;
  std::atomic<bool> running_{false};
  mutable std::mutex mutex_;  // everything below
  std::condition_variable fresh_;
  cv::Mat newest_;            // grey
  std::int64_t newest_stamp_ns_ = 0;
  std::uint64_t newest_sequence_ = 0;
  std::string error_;
  cv::Mat delivered_;         // the frame capture() handed out (valid until the next call)
  std::atomic<std::uint64_t> received_{0}, reconnects_{0}, timeouts_{0};
  struct Capture;
  std::unique_ptr<Capture> capture_;
};

}  // namespace platehand::drivers::opencv_camera
