#pragma once
// An IP camera's MJPEG-over-HTTP stream (multipart/x-mixed-replace) through OpenCV's
// VideoCapture (FFmpeg backend), as `drivers.camera: {type: stream}`. Non-RT.
//
// A reader thread reads the stream continuously and keeps only the newest frame: the
// stream is live, and a frame left queued in the socket while nobody asked would show
// the arm where it was seconds ago. capture() waits for a frame that arrived after the
// call began (the executor captures once R1 has settled).
//
// The frame's stamp is its capture time when `capture_time: embedded`: the stamp the
// camera wrote into the image's top rows (frame_stamp.hpp; `platehand hil` does), read
// and then painted over before vision sees the frame. VideoCapture does not surface the
// parts' headers, so `X-Capture-Time-Ns` cannot be used. With `capture_time: arrival`
// (an ordinary IP camera) it is the arrival on CLOCK_MONOTONIC, late by the exposure,
// encode and transfer time. Either way the executor looks up R1's pose at that stamp.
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
  bool embedded_capture_time = false;  // the stamp is in the pixels (frame_stamp.hpp)
};

class StreamCamera final : public hal::CameraInterface {
 public:
  explicit StreamCamera(StreamCameraConfig config);
  ~StreamCamera() override;
  // kOk with the newest frame that arrived after the call began; kError after the timeout.
  hal::ReturnType capture(hal::CameraFrame& frame, std::int64_t timeout_ns) override;
  // The reader thread receives every frame whether or not anyone captures: faulted when
  // none arrived for kSilentBoundS (a stopped stream, a lost link).
  hal::LinkHealth health() override;
  static constexpr double kSilentBoundS = 2.0;
  void set_intrinsics(const hal::CameraIntrinsics& intrinsics) noexcept { intrinsics_ = intrinsics; }
  std::string error() const;
  std::string last_error() const override { return error(); }
  std::uint64_t frames_received() const noexcept { return received_.load(); }
  std::uint64_t reconnects() const noexcept { return reconnects_.load(); }
  std::uint64_t capture_timeouts() const noexcept { return timeouts_.load(); }
  // With embedded_capture_time: frames whose strip did not decode (stamped on arrival instead).
  std::uint64_t frames_without_stamp() const noexcept { return unstamped_.load(); }
  // The newest frame's arrival minus its embedded capture time (0 without one).
  std::int64_t last_transfer_ns() const noexcept { return transfer_ns_.load(); }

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
  std::int64_t newest_stamp_ns_ = 0;    // capture time (embedded) or arrival
  std::int64_t newest_arrival_ns_ = 0;
  std::uint64_t newest_sequence_ = 0;
  std::string error_;
  cv::Mat delivered_;         // the frame capture() handed out (valid until the next call)
  std::atomic<std::uint64_t> received_{0}, reconnects_{0}, timeouts_{0}, unstamped_{0};
  std::atomic<std::int64_t> transfer_ns_{0};
  struct Capture;
  std::unique_ptr<Capture> capture_;
};

}  // namespace platehand::drivers::opencv_camera
