#pragma once
// Capture in its own thread: frames go into a small pool and through an SPSC ring of
// slot indices to the vision worker, which takes the newest; frames it skips, and frames
// that arrive while every slot is queued, are dropped and counted. Non-RT.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>

#include <opencv2/core.hpp>

#include "hal/camera.hpp"
#include "rt/spsc_ring.hpp"

namespace platehand::drivers::opencv_camera {

struct CapturedFrame {
  hal::StreamHeader header;
  cv::Mat grey;  // owned copy
};

class CaptureThread {
 public:
  static constexpr std::size_t kQueue = 4;
  // `camera` must be active; capture() is called in the thread until it stops or returns DEACTIVATE.
  explicit CaptureThread(hal::CameraInterface& camera);
  ~CaptureThread();
  CaptureThread(const CaptureThread&) = delete;
  CaptureThread& operator=(const CaptureThread&) = delete;

  // Consumer: the newest queued frame (older queued ones are dropped); false if none.
  bool pop(CapturedFrame& out);
  void stop();
  bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }
  std::uint64_t captured() const noexcept { return captured_.load(); }
  std::uint64_t dropped() const noexcept { return dropped_.load(); }
  std::uint64_t errors() const noexcept { return errors_.load(); }

 private:
  void run();
  hal::CameraInterface& camera_;
  std::array<CapturedFrame, kQueue + 2> pool_;
  rt::SpscRing<int, 8> ready_;      // producer -> consumer
  rt::SpscRing<int, 8> free_;       // consumer -> producer
  std::atomic<bool> running_{true};
  std::atomic<bool> finished_{false};
  std::atomic<std::uint64_t> captured_{0}, dropped_{0}, errors_{0};
  std::thread thread_;
};

}  // namespace platehand::drivers::opencv_camera
