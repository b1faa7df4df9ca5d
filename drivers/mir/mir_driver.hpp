#pragma once
// hal::MobileBaseInterface over a MiR 250's REST API (cpp-httplib, nlohmann-json). All
// of it is non-RT: the executor calls it from its own thread.
//   configure: GET /status (reachable, credentials accepted), GET /missions, and every
//              station's navigate and dock mission (lab.yaml) must exist on the robot.
//   activate:  refuses a robot with errors (they are named); PUT /status Ready.
//   navigate_to / dock_at: POST /mission_queue with the station's mission; motion()
//              polls GET /mission_queue/{id} (at most every poll_period_ms) until Done or
//              Aborted, or deletes the queue after mission_timeout_s.
//   deactivate: a running mission is deleted and the robot paused.
//   health:     between missions GET /status every 4 poll periods; the same loss bound as a mission's polls.
// The pose estimate is /status's position, with the bound of how it got there: SLAM
// after a drive, the VL marker's after a dock (study 2.1).
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "config/lab_config.hpp"
#include "drivers/mir/mir_json.hpp"
#include "drivers/mir/mir_params.hpp"
#include "hal/mobile_base.hpp"
#include "rt/clock.hpp"

namespace platehand::drivers::mir {

class MirBaseDriver final : public hal::MobileBaseInterface {
 public:
  MirBaseDriver(const MirParams& params, std::vector<config::StationConfig> stations, const rt::Clock& clock);
  ~MirBaseDriver() override;

  hal::BaseRequestStatus navigate_to(std::string_view waypoint_name) override;
  hal::BaseRequestStatus dock_at(std::string_view vl_marker_name) override;
  hal::BaseMotion motion() override;
  hal::BasePoseEstimate pose_estimate() override;
  // Idle: GET /status at most every kIdlePollFactor x poll_period_ms (1 s by default);
  // faulted after max_failed_polls failures in a row or link_lost_after_s without an
  // answer, as during a mission.
  hal::BaseHealth health() override;
  static constexpr double kIdlePollFactor = 4.0;
  // /status's battery_percentage from the newest answer (any thread). /status has no
  // charging flag, so `charging` is always false: a MiR on its charger reads as not charging.
  hal::BaseBattery battery() override;

  std::string last_error() const override { return last_error_; }
  std::uint64_t failed_requests() const noexcept { return failed_requests_; }

 private:
  struct Http;
  hal::CallbackReturn on_configure() override;
  hal::CallbackReturn on_activate() override;
  hal::CallbackReturn on_deactivate() override;
  // One request; false (and last_error_) on a transport error, a non-2xx answer or a body
  // the decoder refuses.
  bool request(const char* method, const std::string& path, const std::string& body, std::string& answer);
  bool refresh_status();
  hal::BaseRequestStatus start(const std::string& mission_name, bool dock);
  void fail(const std::string& why);
  // A poll that got no usable answer: counted, and the motion fails once the link counts
  // as lost (params_.max_failed_polls in a row, or link_lost_after_s since a good answer).
  void poll_failed(std::int64_t now_ns);
  // The one loss rule, for a mission's polls and the idle health alike.
  bool link_lost(double silent_s) const noexcept {
    return failed_polls_in_a_row_ >= params_.max_failed_polls || silent_s >= params_.link_lost_after_s;
  }

  MirParams params_;
  std::vector<config::StationConfig> stations_;
  const rt::Clock& clock_;
  std::unique_ptr<Http> http_;
  std::string auth_;
  std::map<std::string, std::string> guid_by_name_;
  hal::BaseMotion motion_;
  hal::BasePoseEstimate estimate_;
  long queue_id_ = -1;
  bool docking_ = false;
  std::int64_t started_ns_ = 0, next_poll_ns_ = 0;
  std::string mission_name_;
  std::string last_error_;
  std::uint64_t failed_requests_ = 0;
  int failed_polls_in_a_row_ = 0;
  std::int64_t last_good_poll_ns_ = 0;
  std::int64_t next_idle_poll_ns_ = 0;
  mutable std::mutex battery_mutex_;  // battery_ only: read from any thread
  hal::BaseBattery battery_;
};

}  // namespace platehand::drivers::mir
