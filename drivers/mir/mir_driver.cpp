#include "drivers/mir/mir_driver.hpp"

#include <cstdio>

#include <chrono>
#include <cmath>

#include "drivers/mir/mir_protocol.hpp"
#include "geometry/se3.hpp"
// Last: <resolv.h> under httplib defines `_res`, which Eigen's headers use as a name.
#include <httplib.h>

namespace platehand::drivers::mir {

struct MirBaseDriver::Http {
  explicit Http(const MirParams& p) : client(p.host, p.port) {
    const std::chrono::duration<double, std::milli> timeout(p.request_timeout_ms);
    client.set_connection_timeout(timeout);
    client.set_read_timeout(timeout);
    client.set_write_timeout(timeout);
  }
  httplib::Client client;
};

MirBaseDriver::MirBaseDriver(const MirParams& params, std::vector<config::StationConfig> stations, const rt::Clock& clock)
    : params_(params), stations_(std::move(stations)), clock_(clock) {
  auth_ = basic_auth_header(params_.user, params_.password);
}

MirBaseDriver::~MirBaseDriver() = default;

bool MirBaseDriver::request(const char* method, const std::string& path, const std::string& body, std::string& answer) {
  const std::string url = std::string(kApiPrefix) + path;
  const httplib::Headers headers = {{"Authorization", auth_}, {"Accept-Language", "en_US"}};
  const std::string m = method;
  httplib::Result r = m == "GET"    ? http_->client.Get(url, headers)
                      : m == "PUT"  ? http_->client.Put(url, headers, body, "application/json")
                      : m == "POST" ? http_->client.Post(url, headers, body, "application/json")
                                    : http_->client.Delete(url, headers);
  const std::string what = m + " " + path + " at " + params_.host + ":" + std::to_string(params_.port);
  if (!r) {
    last_error_ = what + ": " + httplib::to_string(r.error());
    ++failed_requests_;
    return false;
  }
  if (r->status == 401 || r->status == 403) {
    last_error_ = what + ": the MiR refused the credentials of user '" + params_.user + "' (" + std::to_string(r->status) + ")";
    ++failed_requests_;
    return false;
  }
  if (r->status < 200 || r->status >= 300) {
    last_error_ = what + ": HTTP " + std::to_string(r->status) + (r->body.empty() ? "" : " " + r->body.substr(0, 200));
    ++failed_requests_;
    return false;
  }
  answer = r->body;
  return true;
}

hal::BaseBattery MirBaseDriver::battery() {
  const std::lock_guard lock(battery_mutex_);
  return battery_;
}

bool MirBaseDriver::refresh_status() {
  std::string body;
  if (!request("GET", "/status", "", body)) return false;
  try {
    const MirStatus s = decode_status(body);
    estimate_.T_map_base = geometry::make_pose_rpy(s.x_m, s.y_m, 0, 0, 0, geometry::deg_to_rad(s.orientation_deg));
    estimate_.header.stamp_ns = clock_.now_ns();
    ++estimate_.header.sequence;
    {
      const std::lock_guard lock(battery_mutex_);
      battery_.known = true;
      battery_.charge_percent = s.battery_percentage;
      battery_.reported_ns = estimate_.header.stamp_ns;
    }
    if (!s.errors.empty()) last_error_ = "the MiR reports: " + s.errors.front();
    return true;
  } catch (const MirJsonError& e) {
    last_error_ = e.what();
    ++failed_requests_;
    return false;
  }
}

hal::CallbackReturn MirBaseDriver::on_configure() {
  http_ = std::make_unique<Http>(params_);
  if (!refresh_status()) return hal::CallbackReturn::kError;
  std::string body;
  if (!request("GET", "/missions", "", body)) return hal::CallbackReturn::kError;
  try {
    guid_by_name_.clear();
    for (const MirMission& m : decode_missions(body)) guid_by_name_[m.name] = m.guid;
  } catch (const MirJsonError& e) {
    last_error_ = e.what();
    return hal::CallbackReturn::kError;
  }
  std::string missing;
  for (const auto& s : stations_)
    for (const std::string* name : {&s.navigate_mission, &s.dock_mission})
      if (!guid_by_name_.count(*name)) missing += (missing.empty() ? "" : ", ") + ("'" + *name + "' (station " + s.name + ")");
  if (!missing.empty()) {
    last_error_ = "the MiR has no mission named " + missing + ": create them, or name existing ones in lab.yaml's "
                  "stations[].navigate_mission / dock_mission";
    return hal::CallbackReturn::kError;
  }
  estimate_.position_error_bound_m = params_.slam_error_bound_mm * 1e-3;
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn MirBaseDriver::on_activate() {
  std::string body;
  if (!request("GET", "/status", "", body)) return hal::CallbackReturn::kError;
  try {
    const MirStatus s = decode_status(body);
    if (!s.errors.empty()) {
      std::string all;
      for (const auto& e : s.errors) all += (all.empty() ? "" : "; ") + e;
      last_error_ = "the MiR has errors (clear them on the robot first): " + all;
      return hal::CallbackReturn::kError;
    }
  } catch (const MirJsonError& e) {
    last_error_ = e.what();
    return hal::CallbackReturn::kError;
  }
  if (!request("PUT", "/status", R"({"state_id": 3})", body)) return hal::CallbackReturn::kError;  // Ready
  motion_ = hal::BaseMotion{};
  failed_polls_in_a_row_ = 0;
  last_good_poll_ns_ = clock_.now_ns();  // it just answered
  next_idle_poll_ns_ = last_good_poll_ns_ + static_cast<std::int64_t>(kIdlePollFactor * params_.poll_period_ms * 1e6);
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn MirBaseDriver::on_deactivate() {
  std::string body;
  if (motion_.state == hal::BaseMotionState::kMoving) (void)request("DELETE", "/mission_queue", "", body);
  (void)request("PUT", "/status", R"({"state_id": 4})", body);  // Pause
  motion_.state = hal::BaseMotionState::kIdle;
  return hal::CallbackReturn::kSuccess;
}

void MirBaseDriver::fail(const std::string& why) {
  last_error_ = why;
  motion_.state = hal::BaseMotionState::kFailed;
  motion_.set_failure(why);
}

hal::BaseRequestStatus MirBaseDriver::start(const std::string& mission_name, bool dock) {
  if (!is_active()) return hal::BaseRequestStatus::kFailed;
  if (motion().state == hal::BaseMotionState::kMoving) return hal::BaseRequestStatus::kBusy;
  const auto guid = guid_by_name_.find(mission_name);
  if (guid == guid_by_name_.end()) {
    last_error_ = "no mission named '" + mission_name + "'";
    return hal::BaseRequestStatus::kFailed;
  }
  std::string body;
  if (!request("POST", "/mission_queue", encode_mission_request(guid->second), body)) return hal::BaseRequestStatus::kFailed;
  try {
    queue_id_ = decode_queued_id(body);
  } catch (const MirJsonError& e) {
    last_error_ = e.what();
    return hal::BaseRequestStatus::kFailed;
  }
  mission_name_ = mission_name;
  docking_ = dock;
  started_ns_ = clock_.now_ns();
  next_poll_ns_ = started_ns_;
  last_good_poll_ns_ = started_ns_;  // the POST that queued it was answered
  failed_polls_in_a_row_ = 0;
  ++motion_.request;
  motion_.state = hal::BaseMotionState::kMoving;
  motion_.failure[0] = '\0';
  motion_.expected_end_ns = started_ns_ + static_cast<std::int64_t>(params_.poll_period_ms * 1e6);
  estimate_.docked = false;
  return hal::BaseRequestStatus::kAccepted;
}

hal::BaseRequestStatus MirBaseDriver::navigate_to(std::string_view waypoint) {
  for (const auto& s : stations_)
    if (s.name == waypoint) return start(s.navigate_mission, false);
  return hal::BaseRequestStatus::kUnknownWaypoint;
}

hal::BaseRequestStatus MirBaseDriver::dock_at(std::string_view marker) {
  for (const auto& s : stations_)
    if (s.vl_marker == marker || (s.vl_marker.empty() && s.name == marker)) return start(s.dock_mission, true);
  return hal::BaseRequestStatus::kUnknownMarker;
}

hal::BaseMotion MirBaseDriver::motion() {
  if (motion_.state != hal::BaseMotionState::kMoving) return motion_;
  const std::int64_t now = clock_.now_ns();
  const auto period = static_cast<std::int64_t>(params_.poll_period_ms * 1e6);
  if (now < next_poll_ns_) {
    motion_.expected_end_ns = next_poll_ns_;
    return motion_;
  }
  next_poll_ns_ = now + period;
  motion_.expected_end_ns = next_poll_ns_;  // "look again then": MiR gives no arrival estimate
  std::string body;
  if (static_cast<double>(now - started_ns_) * 1e-9 > params_.mission_timeout_s) {
    (void)request("DELETE", "/mission_queue", "", body);
    fail("mission '" + mission_name_ + "' not done within " + std::to_string(static_cast<int>(params_.mission_timeout_s)) +
         " s; the queue was deleted");
    return motion_;
  }
  if (!request("GET", "/mission_queue/" + std::to_string(queue_id_), "", body)) {
    poll_failed(now);  // tried again next poll, until the link counts as lost
    return motion_;
  }
  MissionQueueEntry e;
  try {
    e = decode_queue_entry(body);
  } catch (const MirJsonError& err) {
    last_error_ = err.what();
    ++failed_requests_;
    poll_failed(now);
    return motion_;
  }
  failed_polls_in_a_row_ = 0;
  last_good_poll_ns_ = now;
  if (e.state == MissionState::kDone) {
    if (!refresh_status()) {
      next_poll_ns_ = now;  // the mission is done; the pose must be fresh before arrival is reported
      return motion_;
    }
    estimate_.docked = docking_;
    estimate_.position_error_bound_m = (docking_ ? params_.dock_error_bound_mm : params_.slam_error_bound_mm) * 1e-3;
    motion_.state = hal::BaseMotionState::kArrived;
  } else if (e.state == MissionState::kAborted) {
    (void)refresh_status();
    fail("mission '" + mission_name_ + "' aborted by the MiR" + (e.message.empty() ? "" : ": " + e.message));
  }
  return motion_;
}

hal::BaseHealth MirBaseDriver::health() {
  const std::int64_t now = clock_.now_ns();
  if (is_active() && motion_.state != hal::BaseMotionState::kMoving && now >= next_idle_poll_ns_) {
    next_idle_poll_ns_ = now + static_cast<std::int64_t>(kIdlePollFactor * params_.poll_period_ms * 1e6);
    if (refresh_status()) {
      failed_polls_in_a_row_ = 0;
      last_good_poll_ns_ = now;
    } else {
      ++failed_polls_in_a_row_;
    }
  }
  hal::BaseHealth h;
  h.failed_requests_in_a_row = static_cast<std::uint32_t>(std::max(0, failed_polls_in_a_row_));
  h.silent_s = last_good_poll_ns_ > 0 ? static_cast<double>(now - last_good_poll_ns_) * 1e-9 : 0.0;
  if (!is_active()) {
    h.ok = false;
    h.set_cause("the MiR driver is not active");
  } else if (link_lost(h.silent_s)) {
    h.ok = false;
    h.set_cause("MiR link lost: " + std::to_string(failed_polls_in_a_row_) + " failed requests in a row, no answer for " +
                std::to_string(static_cast<int>(h.silent_s)) + " s (bound: " + std::to_string(params_.max_failed_polls) +
                " requests or " + std::to_string(static_cast<int>(params_.link_lost_after_s)) + " s): " + last_error_);
  }
  return h;
}

void MirBaseDriver::poll_failed(std::int64_t now_ns) {
  ++failed_polls_in_a_row_;
  const double silent_s = static_cast<double>(now_ns - last_good_poll_ns_) * 1e-9;
  if (!link_lost(silent_s)) return;
  char why[96];
  std::snprintf(why, sizeof why, "%d failed polls in a row, %.1f s after its last answer", failed_polls_in_a_row_, silent_s);
  fail("the MiR at " + params_.host + ":" + std::to_string(params_.port) + " is lost during mission '" + mission_name_ +
       "': " + why + " (last: " + last_error_ + ")");
}

hal::BasePoseEstimate MirBaseDriver::pose_estimate() {
  (void)motion();
  return estimate_;
}

}  // namespace platehand::drivers::mir
