#include "drivers/opencv_camera/capture_thread.hpp"

#include <chrono>

namespace platehand::drivers::opencv_camera {

CaptureThread::CaptureThread(hal::CameraInterface& camera) : camera_(camera) {
  for (int i = 0; i < static_cast<int>(pool_.size()); ++i) free_.try_push(i);
  thread_ = std::thread([this] { run(); });
}

CaptureThread::~CaptureThread() { stop(); }

void CaptureThread::stop() {
  running_.store(false, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void CaptureThread::run() {
  while (running_.load(std::memory_order_acquire)) {
    hal::CameraFrame frame;
    const hal::ReturnType r = camera_.capture(frame, 100'000'000);
    if (r == hal::ReturnType::kDeactivate) break;
    if (r != hal::ReturnType::kOk) {
      errors_.fetch_add(1);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    int slot = -1;
    if (!free_.try_pop(slot)) {
      dropped_.fetch_add(1);  // worker behind and every slot queued: this frame is dropped
      continue;
    }
    CapturedFrame& f = pool_[static_cast<std::size_t>(slot)];
    f.header = frame.header;
    cv::Mat(frame.height_px, frame.width_px, CV_8U, const_cast<std::uint8_t*>(frame.pixels.data()),
            static_cast<std::size_t>(frame.stride_bytes))
        .copyTo(f.grey);
    ready_.try_push(slot);
    captured_.fetch_add(1);
  }
  finished_.store(true, std::memory_order_release);
}

bool CaptureThread::pop(CapturedFrame& out) {
  int slot = -1;
  if (!ready_.try_pop(slot)) return false;
  // Only the newest queued frame matters to the worker; older ones are dropped and counted.
  int newer = -1;
  while (ready_.try_pop(newer)) {
    free_.try_push(slot);
    dropped_.fetch_add(1);
    slot = newer;
  }
  out.header = pool_[static_cast<std::size_t>(slot)].header;
  pool_[static_cast<std::size_t>(slot)].grey.copyTo(out.grey);
  free_.try_push(slot);
  return true;
}

}  // namespace platehand::drivers::opencv_camera
