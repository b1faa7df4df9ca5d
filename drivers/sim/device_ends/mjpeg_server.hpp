#pragma once
// The device side of `drivers.camera: {type: stream}` in `platehand hil`: the simulated
// wrist camera served as an IP camera serves it, MJPEG over HTTP
// (multipart/x-mixed-replace; every part image/jpeg with Content-Length). Each frame is
// rendered when it is sent, from the world's true camera pose at that moment (R1's true
// TCP and the true mount). Its capture time (CLOCK_MONOTONIC) is written into the image's
// top rows (opencv_camera/frame_stamp.hpp), which VideoCapture keeps, and also sent as
// the part's X-Capture-Time-Ns header for clients that read headers.
// One HTTP thread per client renders its own frames. Non-RT.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "drivers/sim/world/sim_world.hpp"

namespace platehand::drivers::sim_camera {

class SimCameraDriver;

struct MjpegServerParams {
  std::string bind_address = "127.0.0.1";
  int port = 0;                 // 0: the OS picks (bound_port() says which)
  std::string path = "/wrist.mjpg";
  double fps = 15.0;
  int jpeg_quality = 90;
  bool embed_capture_time = true;  // write the capture stamp into the top rows (frame_stamp.hpp)
};

class MjpegServer {
 public:
  // Listens; throws std::runtime_error naming the address when it cannot.
  MjpegServer(sim::SimWorld& world, const std::string& dictionary, std::uint64_t seed, const MjpegServerParams& params);
  ~MjpegServer();
  MjpegServer(const MjpegServer&) = delete;
  MjpegServer& operator=(const MjpegServer&) = delete;

  int bound_port() const noexcept { return bound_port_; }
  // Faults (HIL): send no frame until this CLOCK_MONOTONIC time (the stream stays open).
  void freeze_until(std::int64_t until_ns) noexcept { freeze_until_ns_.store(until_ns); }
  std::uint64_t frames_sent() const noexcept { return frames_sent_.load(); }
  std::uint64_t clients() const noexcept { return clients_.load(); }

 private:
  struct Server;
  // One rendered, encoded frame (under render_mutex_: the renderer is not thread-safe).
  bool render_jpeg(std::string& jpeg, std::int64_t& stamp_ns);
  sim::SimWorld& world_;
  MjpegServerParams params_;
  std::mutex render_mutex_;
  std::unique_ptr<SimCameraDriver> camera_;
  std::unique_ptr<Server> server_;
  std::thread thread_;
  int bound_port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<std::int64_t> freeze_until_ns_{0};
  std::atomic<std::uint64_t> frames_sent_{0}, clients_{0};
};

}  // namespace platehand::drivers::sim_camera
