#pragma once
// Camera frames travel capture thread -> vision worker. They never enter the RT loop.
#include <array>
#include <cstdint>
#include <span>

#include "hal/lifecycle.hpp"
#include "hal/link_health.hpp"
#include "hal/types.hpp"

namespace platehand::hal {

struct CameraIntrinsics {
  int width_px = 640;
  int height_px = 480;
  double fx = 600.0, fy = 600.0, cx = 320.0, cy = 240.0;
  std::array<double, 5> distortion{};  // OpenCV order: k1 k2 p1 p2 k3
};

// A view of an 8-bit grey image owned by the driver's frame pool; valid until the
// consumer hands the frame back (see the driver's capture API).
struct CameraFrame {
  StreamHeader header;
  CameraIntrinsics intrinsics;
  int width_px = 0;
  int height_px = 0;
  int stride_bytes = 0;
  std::span<const std::uint8_t> pixels;
};

class CameraInterface : public LifecycleComponent {
 public:
  // Non-RT: block until the next frame is available (or timeout); kDeactivate at the end of a
  // recording, kError on a device fault. The frame's pixels stay valid until the next call.
  virtual ReturnType capture(CameraFrame& frame, std::int64_t timeout_ns) = 0;
  // Non-RT. The camera's link: a stream that stopped delivering, or captures that failed
  // in a row, fault it. Cheap: it reads what the driver has counted, it captures nothing.
  virtual LinkHealth health() = 0;
};

}  // namespace platehand::hal
