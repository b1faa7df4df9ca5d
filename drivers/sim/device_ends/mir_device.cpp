#include "drivers/sim/device_ends/mir_device.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "drivers/mir/mir_protocol.hpp"
#include "drivers/sim/device_ends/http_listener.hpp"
#include "geometry/se3.hpp"
// Last: <resolv.h> under httplib defines `_res`, which Eigen's headers use as a name.
#include <httplib.h>

namespace platehand::drivers::sim {

struct SimMir::Server {
  httplib::Server http;
};

SimMir::SimMir(hal::MobileBaseInterface& base, const std::vector<config::StationConfig>& stations,
               const SimMirParams& params)
    : base_(base), params_(params), stations_(stations), server_(std::make_unique<Server>()) {
  expected_auth_ = mir::basic_auth_header(params_.user, params_.password);
  for (const auto& s : stations) {
    missions_.push_back({"nav-" + s.name, s.navigate_mission, s.name, false});
    missions_.push_back({"dock-" + s.name, s.dock_mission, s.name, true});
  }
  status_.state_id = state_id_;
  status_.state_text = "Ready";
  status_.battery_percentage = params_.battery_percentage;
  route();
  bound_port_ = listen_in_background(server_->http, params_.bind_address, params_.port, "the simulated MiR", thread_);
  poll();
}

SimMir::~SimMir() {
  stop_listening(server_->http, thread_);
}

void SimMir::route() {
  using nlohmann::json;
  httplib::Server& h = server_->http;
  const std::string api = mir::kApiPrefix;
  auto authorised = [this](const httplib::Request& req, httplib::Response& res) {
    requests_.fetch_add(1);
    if (req.get_header_value("Authorization") == expected_auth_) return true;
    res.status = 401;
    res.set_content(R"({"error_code": "401", "error_human": "Unauthorized"})", "application/json");
    return false;
  };
  auto bad_request = [](httplib::Response& res, const std::string& why) {
    res.status = 400;
    res.set_content(json{{"error_code", "400"}, {"error_human", why}}.dump(), "application/json");
  };
  h.Get(api + "/status", [=, this](const httplib::Request& req, httplib::Response& res) {
    if (!authorised(req, res)) return;
    const std::lock_guard<std::mutex> lock(mutex_);
    res.set_content(mir::encode_status(status_), "application/json");
  });
  h.Put(api + "/status", [=, this](const httplib::Request& req, httplib::Response& res) {
    if (!authorised(req, res)) return;
    const json body = json::parse(req.body, nullptr, false);
    const std::lock_guard<std::mutex> lock(mutex_);
    if (body.is_object() && body.contains("clear_error") && body["clear_error"] == true) {
      status_.errors.clear();
    } else if (body.is_object() && body.contains("state_id") && body["state_id"].is_number_integer() &&
               (body["state_id"] == 3 || body["state_id"] == 4)) {
      state_id_ = body["state_id"].get<int>();
    } else {
      return bad_request(res, "expected {\"state_id\": 3 or 4} or {\"clear_error\": true}");
    }
    res.set_content(mir::encode_status(status_), "application/json");
  });
  h.Get(api + "/missions", [=, this](const httplib::Request& req, httplib::Response& res) {
    if (!authorised(req, res)) return;
    std::vector<mir::MirMission> list;
    for (const auto& m : missions_) list.push_back({m.guid, m.name});
    res.set_content(mir::encode_missions(list), "application/json");
  });
  h.Post(api + "/mission_queue", [=, this](const httplib::Request& req, httplib::Response& res) {
    if (!authorised(req, res)) return;
    const json body = json::parse(req.body, nullptr, false);
    if (!body.is_object() || !body.contains("mission_id") || !body["mission_id"].is_string())
      return bad_request(res, "expected {\"mission_id\": GUID, \"parameters\": [...]}");
    const std::string guid = body["mission_id"].get<std::string>();
    std::size_t index = missions_.size();
    for (std::size_t i = 0; i < missions_.size(); ++i)
      if (missions_[i].guid == guid) index = i;
    if (index == missions_.size()) {
      res.status = 404;
      res.set_content(json{{"error_code", "404"}, {"error_human", "no mission " + guid}}.dump(), "application/json");
      return;
    }
    const std::lock_guard<std::mutex> lock(mutex_);
    Queued q;
    q.id = next_id_++;
    q.mission = index;
    queue_.push_back(q);
    res.status = 201;
    res.set_content(json{{"id", q.id}, {"mission_id", guid}, {"state", "Pending"}}.dump(), "application/json");
  });
  h.Get(api + R"(/mission_queue/(\d+))", [=, this](const httplib::Request& req, httplib::Response& res) {
    if (!authorised(req, res)) return;
    const long id = std::stol(req.matches[1]);
    const std::lock_guard<std::mutex> lock(mutex_);
    for (const Queued& q : queue_)
      if (q.id == id) {
        mir::MissionQueueEntry e{q.id, q.state, q.message};
        res.set_content(mir::encode_queue_entry(e), "application/json");
        return;
      }
    res.status = 404;
    res.set_content(R"({"error_code": "404", "error_human": "no such queue entry"})", "application/json");
  });
  h.Delete(api + "/mission_queue", [=, this](const httplib::Request& req, httplib::Response& res) {
    if (!authorised(req, res)) return;
    const std::lock_guard<std::mutex> lock(mutex_);
    for (Queued& q : queue_)
      if (q.state == mir::MissionState::kPending || q.state == mir::MissionState::kExecuting) {
        q.state = mir::MissionState::kAborted;
        q.message = "deleted from the queue";
      }
    res.status = 204;
  });
}

std::vector<std::string> SimMir::take_docked_stations() {
  const std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> out;
  out.swap(docked_stations_);
  return out;
}

void SimMir::poll() {
  const hal::BaseMotion m = base_.motion();
  const hal::BasePoseEstimate e = base_.pose_estimate();
  const hal::BaseBattery battery = base_.battery();
  const std::lock_guard<std::mutex> lock(mutex_);
  if (battery.known) status_.battery_percentage = battery.charge_percent;
  Queued* executing = nullptr;
  Queued* pending = nullptr;
  for (Queued& q : queue_) {
    if (q.state == mir::MissionState::kExecuting && executing == nullptr) executing = &q;
    if (q.state == mir::MissionState::kPending && pending == nullptr) pending = &q;
  }
  if (executing != nullptr) {
    if (m.state == hal::BaseMotionState::kArrived) {
      executing->state = mir::MissionState::kDone;
      const Mission& done = missions_[executing->mission];
      if (done.dock) docked_stations_.push_back(done.station);
    } else if (m.state == hal::BaseMotionState::kFailed) {
      executing->state = mir::MissionState::kAborted;
      executing->message = "the simulated base failed";
    }
  } else if (pending != nullptr && state_id_ == static_cast<int>(mir::StateId::kReady) && m.state != hal::BaseMotionState::kMoving) {
    const Mission& mission = missions_[pending->mission];
    if (abort_next_.exchange(false)) {
      pending->state = mir::MissionState::kAborted;
      pending->message = "Failed to reach goal: path blocked (simulated fault)";
    } else {
      const config::StationConfig* station = nullptr;
      for (const auto& s : stations_)
        if (s.name == mission.station) station = &s;
      const hal::BaseRequestStatus r =
          mission.dock ? base_.dock_at(station->vl_marker.empty() ? station->name : station->vl_marker)
                       : base_.navigate_to(station->name);
      pending->state = r == hal::BaseRequestStatus::kAccepted ? mir::MissionState::kExecuting : mir::MissionState::kAborted;
      if (r != hal::BaseRequestStatus::kAccepted) pending->message = std::string("the base refused: ") + hal::to_string(r);
    }
  }
  // Old entries go; the newest 64 stay for GET /mission_queue/{id}.
  while (queue_.size() > 64 && queue_.front().state != mir::MissionState::kPending &&
         queue_.front().state != mir::MissionState::kExecuting)
    queue_.pop_front();
  status_.state_id = executing != nullptr ? static_cast<int>(mir::StateId::kExecuting) : state_id_;
  status_.state_text = status_.state_id == 5 ? "Executing" : state_id_ == 4 ? "Pause" : "Ready";
  status_.x_m = e.T_map_base.translation().x();
  status_.y_m = e.T_map_base.translation().y();
  const Eigen::Matrix3d& R = e.T_map_base.linear();
  status_.orientation_deg = geometry::rad_to_deg(std::atan2(R(1, 0), R(0, 0)));
  status_.mission_queue_id = executing != nullptr ? executing->id : -1;
}

}  // namespace platehand::drivers::sim
