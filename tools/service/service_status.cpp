// LabService's status JSON, device health and the Prometheus metrics text.
#include "tools/service/lab_service.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include "geometry/se3.hpp"
#include "tools/bringup/device_table.hpp"
#include "tools/service/prometheus_text.hpp"
#include "tools/session/records_json.hpp"
#include "tools/service/service_internal.hpp"

namespace platehand::app {

namespace {
// ActionTimes' fields by name, for the status JSON and the metrics.
std::vector<std::pair<const char*, double>> action_time_fields(const fsm::scheduler::ActionTimes& t) {
  return {{"dock", t.dock_s},     {"marker_look", t.marker_look_s}, {"touch", t.touch_s},
          {"pick", t.pick_s},     {"place", t.place_s},             {"retract", t.retract_s},
          {"drive_overhead", t.drive_overhead_s}, {"redock_drive", t.redock_drive_s}};
}
}  // namespace

nlohmann::json LabService::action_times_json_locked() const {
  if (!action_lab_) return {{"error", action_lab_error_}};
  nlohmann::json seconds = nlohmann::json::object();
  for (const auto& [phase, s] : action_time_fields(action_times_.estimate())) seconds[phase] = s;
  return {{"visits", action_times_.visits()}, {"seconds", seconds}};
}

std::vector<LabService::DeviceHealth> LabService::device_health(const fsm::ControllerStatus& ms) const {
  std::vector<DeviceHealth> out;
  const bool stalled = loop_stalled_.load();
  auto stream = [&](const char* device, std::int64_t stamp_ns, std::int64_t bound_ns) {
    DeviceHealth h{device, true, "", static_cast<double>(bound_ns) * 1e-6};
    if (stalled) {
      h.ok = false;
      h.cause = "the RT loop is stalled in a driver call";
    } else if (stamp_ns <= 0) {
      h.ok = false;
      h.cause = "no sample received yet";
    } else if (ms.now_ns - stamp_ns > bound_ns) {
      h.ok = false;
      h.cause = "stale stream: no sample for " + std::to_string((ms.now_ns - stamp_ns) / 1'000'000) + " ms";
    }
    out.push_back(h);
  };
  stream("r1", ms.r1_state.header.stamp_ns, arm_stale_after_ns_);
  stream("r1_ft", ms.r1_ft_stamp_ns, ft_stale_after_ns_);
  stream("r2", ms.r2_state.header.stamp_ns, arm_stale_after_ns_);
  auto gripper = [&](const char* device, const hal::GripperState& g) {
    DeviceHealth h{device, !g.fault && !stalled, "", 0.0};
    if (stalled) h.cause = "the RT loop is stalled in a driver call";
    else if (g.fault) h.cause = std::string("gripper fault: ") + hal::to_string(g.fault_cause) +
                                (g.device_error_code ? " (code " + std::to_string(g.device_error_code) + ")" : "");
    out.push_back(h);
  };
  gripper("r1_gripper", ms.r1_gripper);
  gripper("r2_gripper", ms.gripper);
  {
    const std::lock_guard lock(mismatch_mutex_);
    out.push_back({"base", base_health_.ok, base_health_.ok ? "" : base_health_.cause_text(), 0.0});
    out.push_back({"camera", camera_health_.ok, camera_health_.ok ? "" : camera_health_.cause_text(), 0.0});
    const auto& [name, ih] = instrument_health_;
    out.push_back({"instruments", ih.ok, ih.ok ? "" : name + ": " + ih.cause_text(), 0.0});
  }
  return out;
}

std::string LabService::first_device_fault(const fsm::ControllerStatus& ms) const {
  for (const DeviceHealth& h : device_health(ms))
    if (!h.ok) return h.device + ": " + h.cause;
  return {};
}

std::string LabService::current_device_fault() {
  const std::lock_guard lock(monitor_mutex_);
  refresh_monitor();
  return first_device_fault(monitor_status_);
}

bool LabService::driver_faulted() { return !current_device_fault().empty(); }

std::string LabService::status_line() {
  const std::lock_guard lock(mutex_);
  std::string s = to_string(state_.load());
  if (current_) s += ": " + current_->id + " run " + std::to_string(current_run_) + " " + current_station_ + " " + current_action_ + " " + current_state_;
  if (!fault_acknowledged_) s += " (fault: " + fault_cause_ + ")";
  return s;
}

void LabService::refresh_base_facts(const std::string& station) {
  if (!session_) return;
  BaseFacts f;
  f.battery = session_->base_battery();
  f.pose = session_->base_pose();
  f.pose_known = true;
  const std::lock_guard lock(mismatch_mutex_);
  f.station = station.empty() ? base_facts_.station : station;
  base_facts_ = f;
}

LabService::BaseFacts LabService::base_facts() const {
  const std::lock_guard lock(mismatch_mutex_);
  return base_facts_;
}

namespace {
nlohmann::json base_json(const LabService::BaseFacts& f, std::int64_t now_ns) {
  nlohmann::json battery = nullptr;
  if (f.battery.known)
    battery = {{"charge_percent", f.battery.charge_percent}, {"charging", f.battery.charging},
               {"age_s", std::max(0.0, static_cast<double>(now_ns - f.battery.reported_ns) * 1e-9)}};
  nlohmann::json pose = nullptr;
  if (f.pose_known) {
    const Eigen::Isometry3d& T = f.pose.T_map_base;
    pose = {{"x_mm", T.translation().x() * 1e3}, {"y_mm", T.translation().y() * 1e3},
            {"theta_deg", geometry::rad_to_deg(std::atan2(T.linear()(1, 0), T.linear()(0, 0)))},
            {"docked", f.pose.docked}, {"error_bound_mm", f.pose.position_error_bound_m * 1e3}};
  }
  return {{"battery", battery}, {"pose", pose}, {"station", f.station.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.station)}};
}
}  // namespace

nlohmann::json LabService::status() {
  const BaseFacts base = base_facts();
  fsm::ControllerStatus ms;
  rt::CycleStatsSummary loop;
  bool real = false;
  std::uint64_t beat = 0;
  std::int64_t base_now_ns = 0;
  {
    const std::lock_guard lock(monitor_mutex_);
    refresh_monitor();
    ms = monitor_status_;
    loop = monitor_stats_.summary();
    real = session_ && session_->real_clock();
    beat = session_ ? session_->loop_thread().heartbeat() : 0;
    base_now_ns = session_ ? session_->clock_now_ns() : 0;
  }
  const std::lock_guard lock(mutex_);
  const auto& cs = journal_->state();
  const std::string interrupted = interrupted_job_locked();
  nlohmann::json drivers = nlohmann::json::object();
  const auto& d = robot_.drivers;
  for (const DeviceHealth& h : device_health(ms)) {
    nlohmann::json health = {{"ok", h.ok}, {"cause", h.cause}};
    if (h.bound_ms > 0.0) health["stale_after_ms"] = h.bound_ms;
    drivers[h.device] = {{"health", health}};
  }
  drivers["r1"]["type"] = d.r1.type;
  drivers["r1"]["stale_cycles"] = ms.r1_stale_cycles;
  drivers["r1_ft"]["type"] = d.r1_ft.type;
  drivers["r1_ft"]["stale_cycles"] = ms.r1_ft_stale_cycles;
  drivers["r1_gripper"]["type"] = d.r1_gripper.type;
  drivers["r1_gripper"]["read_errors"] = ms.r1_gripper_read_errors;
  drivers["r2"]["type"] = d.r2.type;
  drivers["r2"]["stale_cycles"] = ms.r2_stale_cycles;
  drivers["r2_gripper"]["type"] = d.r2_gripper.type;
  drivers["r2_gripper"]["read_errors"] = ms.gripper_read_errors;
  drivers["base"]["type"] = d.base.type;
  drivers["camera"]["type"] = d.camera.type;
  drivers["instruments"]["type"] = d.instruments.type;
  nlohmann::json stations = nlohmann::json::array();
  for (const auto& st : lab_.stations) {
    const auto& inst = lab_.instrument(st.instrument);
    stations.push_back({{"name", st.name}, {"instrument", st.instrument},
                        {"x_mm", st.T_map_waypoint.translation().x() * 1e3}, {"y_mm", st.T_map_waypoint.translation().y() * 1e3},
                        {"instrument_x_mm", inst.T_map_inst.translation().x() * 1e3},
                        {"instrument_y_mm", inst.T_map_inst.translation().y() * 1e3}});
  }
  nlohmann::json j = {
      {"state", to_string(state_.load())},
      {"service", {{"uptime_s", unix_now() - started_unix_}, {"robot_config", options_.robot_file.empty() ? "<built-in>" : options_.robot_file},
                   {"lab", options_.lab_file.empty() ? "<built-in>" : options_.lab_file},
                   {"state_dir", options_.state_dir.string()}}},
      {"drivers", drivers},
      {"loop", {{"clock", real ? "real" : "virtual"}, {"cycles", loop.cycles}, {"heartbeat", beat},
                {"wakeup_p50_us", loop.wakeup_p50_us}, {"wakeup_p99_us", loop.wakeup_p99_us}, {"wakeup_max_us", loop.wakeup_max_us},
                {"exec_p99_us", loop.exec_p99_us}, {"overruns", loop.overruns}, {"missed_cycles", loop.missed_cycles},
                {"longest_gap_us", loop.longest_gap_us}, {"stalled", loop_stalled_.load()}}},
      {"custody", {{"plate_at", starting_plate_location()}, {"journal_records", cs.records}, {"last_event", cs.last_event},
                   {"last_time_utc", cs.last_time_utc}, {"interrupted_job", interrupted.empty() ? nlohmann::json(nullptr) : nlohmann::json(interrupted)},
                   {"journal_warning", cs.warning.empty() ? nlohmann::json(nullptr) : nlohmann::json(cs.warning)},
                   {"journal", journal_->file().string()},
                   {"gripper_mismatch", gripper_mismatch().empty() ? nlohmann::json(nullptr) : nlohmann::json(gripper_mismatch())}}},
      {"fault", fault_acknowledged_ ? nlohmann::json(nullptr) : nlohmann::json{{"cause", fault_cause_}, {"acknowledged", false}}},
      {"reload_error", reload_error_.empty() ? nlohmann::json(nullptr) : nlohmann::json(reload_error_)},
      {"queue", queue_.size()},
      {"stations", stations},
      {"action_times", action_times_json_locked()},
      {"base", base_json(base, base_now_ns)},
  };
  if (current_) {
    nlohmann::json steps = nlohmann::json::array();
    for (const auto& r : current_->records)
      for (const auto& s : r.steps) steps.push_back({{"run", r.index + 1}, {"station", s.station}, {"action", config::to_string(s.action)},
                                                     {"outcome", fsm::executor::to_string(s.outcome)}, {"duration_s", s.duration_s}});
    j["job"] = {{"id", current_->id}, {"run", current_run_}, {"station", current_station_}, {"action", current_action_},
                {"state", current_state_}, {"steps_done", steps}};
  } else {
    j["job"] = nullptr;
  }
  // The steps of the job under way, or of the last one, so a page opened late shows them.
  const Job* shown = current_.get();
  if (!shown && !job_order_.empty()) shown = jobs_.at(job_order_.back()).get();
  nlohmann::json recent_steps = nlohmann::json::array();
  if (shown) {
    for (const auto& r : shown->records)
      for (const auto& st : r.steps) {
        nlohmann::json e = step_json(st);
        e["run"] = r.index + 1;
        recent_steps.push_back(e);
      }
    if (shown->batch_record)
      for (const auto& st : shown->batch_record->steps) {
        nlohmann::json e = step_json(st);
        e["run"] = st.run + 1;  // the plate's number in the batch
        recent_steps.push_back(e);
      }
    for (const auto& st : shown->current_steps) {  // the run under way, as its steps finish
      nlohmann::json e = step_json(st);
      e["run"] = shown->batch ? st.run + 1 : static_cast<int>(shown->records.size()) + 1;
      recent_steps.push_back(e);
    }
  }
  // A batch under way (or the last one): every plate's place, and the robot's queue (each
  // plate not done with its next move, furthest along first: what the scheduler chooses from).
  const Job* batch_job = current_ && current_->batch ? current_.get() : nullptr;
  for (auto it = job_order_.rbegin(); !batch_job && !current_ && it != job_order_.rend(); ++it)
    if (jobs_.at(*it)->batch) batch_job = jobs_.at(*it).get();
  if (batch_job) {
    const nlohmann::json plates = batch_json_locked(*batch_job);
    nlohmann::json queue = nlohmann::json::array();
    for (const auto& p : plates)
      if (!p["done"].get<bool>() && p.contains("next"))
        queue.push_back({{"plate", p["id"]}, {"from", p["at"]}, {"to", p["next"]}, {"stage", p["stage"]}});
    std::stable_sort(queue.begin(), queue.end(),
                     [](const nlohmann::json& a, const nlohmann::json& b) { return a["stage"].get<int>() > b["stage"].get<int>(); });
    if (batch_job->state == JobState::kRunning && !current_station_.empty())
      queue.insert(queue.begin(), {{"now", true}, {"station", current_station_}, {"action", current_action_}, {"state", current_state_}});
    j["batch"] = {{"job", batch_job->id}, {"state", to_string(batch_job->state)}, {"schedule", fsm::scheduler::to_string(batch_job->policy)},
                  {"plates", plates}, {"robot_queue", queue}};
  } else {
    j["batch"] = nullptr;
  }
  j["recent_steps"] = recent_steps;
  j["last_station"] = recent_steps.empty() ? nlohmann::json(nullptr) : recent_steps.back()["station"];
  nlohmann::json recent = nlohmann::json::array();
  for (auto it = job_order_.rbegin(); it != job_order_.rend() && recent.size() < 10; ++it) {
    const Job& jb = *jobs_.at(*it);
    recent.push_back({{"id", jb.id}, {"state", to_string(jb.state)}, {"protocol", jb.protocol_name}});
  }
  j["recent_jobs"] = recent;
  return j;
}

std::string LabService::metrics() {
  std::ostringstream out;
  fsm::ControllerStatus ms;
  rt::CycleStats stats;
  {
    const std::lock_guard lock(monitor_mutex_);
    refresh_monitor();
    ms = monitor_status_;
    stats = monitor_stats_;
  }
  histogram_from(out, "platehand_loop_wakeup_latency_seconds", "RT loop wake-up latency past the deadline", stats.wakeup());
  histogram_from(out, "platehand_loop_execution_seconds", "RT loop cycle execution time", stats.execution());
  const rt::CycleStatsSummary s = stats.summary();
  counter(out, "platehand_loop_cycles_total", "RT loop cycles run", static_cast<std::uint64_t>(s.cycles));
  counter(out, "platehand_loop_overruns_total", "RT cycles whose work ended past the next deadline", static_cast<std::uint64_t>(s.overruns));
  counter(out, "platehand_loop_missed_cycles_total", "RT periods skipped after overruns", static_cast<std::uint64_t>(s.missed_cycles));
  out << "# HELP platehand_stale_stream_cycles_total Cycles whose sample from a stream was stale\n"
         "# TYPE platehand_stale_stream_cycles_total counter\n"
      << "platehand_stale_stream_cycles_total{stream=\"r1\"} " << ms.r1_stale_cycles << "\n"
      << "platehand_stale_stream_cycles_total{stream=\"r2\"} " << ms.r2_stale_cycles << "\n"
      << "platehand_stale_stream_cycles_total{stream=\"r1_ft\"} " << ms.r1_ft_stale_cycles << "\n";
  counter(out, "platehand_contacts_detected_total", "Touches that ended in a detected contact", static_cast<std::uint64_t>(ms.contacts_detected));
  out << "# HELP platehand_driver_errors_total Failed reads and refused writes by device\n"
         "# TYPE platehand_driver_errors_total counter\n"
      << "platehand_driver_errors_total{device=\"r2_gripper\",kind=\"read\"} " << ms.gripper_read_errors << "\n"
      << "platehand_driver_errors_total{device=\"r1_gripper\",kind=\"read\"} " << ms.r1_gripper_read_errors << "\n"
      << "platehand_driver_errors_total{device=\"all\",kind=\"rejected_write\"} " << ms.rejected_commands << "\n";
  out << "# HELP platehand_device_healthy 1 while the device's driver reports it healthy (the status's drivers.*.health)\n"
         "# TYPE platehand_device_healthy gauge\n";
  {
    const std::lock_guard monitor(monitor_mutex_);
    for (const DeviceHealth& h : device_health(ms))
      out << "platehand_device_healthy{device=\"" << h.device << "\"} " << (h.ok ? 1 : 0) << "\n";
  }
  const std::lock_guard lock(mutex_);
  out << "# HELP platehand_placements_total Placements by the referee's outcome\n# TYPE platehand_placements_total counter\n";
  for (const char* o : {"success", "minor_misalignment", "failure"})
    out << "platehand_placements_total{outcome=\"" << o << "\"} " << (placements_by_outcome_.count(o) ? placements_by_outcome_.at(o) : 0) << "\n";
  for (const auto& [o, n] : placements_by_outcome_)
    if (o != "success" && o != "minor_misalignment" && o != "failure")
      out << "platehand_placements_total{outcome=\"" << label_escape(o) << "\"} " << n << "\n";
  out << "# HELP platehand_recoveries_total Station recoveries by kind\n# TYPE platehand_recoveries_total counter\n";
  for (const auto& [k, n] : recoveries_by_kind_) out << "platehand_recoveries_total{kind=\"" << label_escape(k) << "\"} " << n << "\n";
  if (action_lab_) {
    const fsm::scheduler::ActionTimes t = action_times_.estimate();
    out << "# HELP platehand_action_time_seconds The robot's mean time per action as measured (the built-in time counts as one sample)\n"
           "# TYPE platehand_action_time_seconds gauge\n";
    for (const auto& [phase, s] : action_time_fields(t)) out << "platehand_action_time_seconds{action=\"" << phase << "\"} " << s << "\n";
  }
  out << "# HELP platehand_jobs_total Jobs ended, by state\n# TYPE platehand_jobs_total counter\n";
  for (const auto& [k, n] : jobs_by_state_) out << "platehand_jobs_total{state=\"" << label_escape(k) << "\"} " << n << "\n";
  out << "# HELP platehand_job_duration_seconds Wall time of finished jobs\n# TYPE platehand_job_duration_seconds histogram\n";
  double sum = 0;
  for (double d : job_durations_s_) sum += d;
  for (double edge : {1.0, 10.0, 60.0, 300.0, 900.0, 1800.0, 3600.0, 7200.0}) {
    std::size_t n = 0;
    for (double d : job_durations_s_) n += d <= edge ? 1 : 0;
    out << "platehand_job_duration_seconds_bucket{le=\"" << edge << "\"} " << n << "\n";
  }
  out << "platehand_job_duration_seconds_bucket{le=\"+Inf\"} " << job_durations_s_.size() << "\n"
      << "platehand_job_duration_seconds_sum " << std::fixed << std::setprecision(3) << sum << std::defaultfloat << std::setprecision(6) << "\n"
      << "platehand_job_duration_seconds_count " << job_durations_s_.size() << "\n";
  out << "# HELP platehand_faulted Whether an unacknowledged fault holds the service\n# TYPE platehand_faulted gauge\n"
      << "platehand_faulted " << (fault_acknowledged_ ? 0 : 1) << "\n";
  return out.str();
}

}  // namespace platehand::app
