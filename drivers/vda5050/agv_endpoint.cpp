#include "drivers/vda5050/agv_endpoint.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

namespace platehand::drivers::vda5050 {

namespace {
std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}
std::chrono::milliseconds ms(double seconds) { return std::chrono::milliseconds(static_cast<std::int64_t>(seconds * 1e3)); }
}  // namespace

AgvEndpoint::AgvEndpoint(MqttLinkConfig link, AgvIdentity identity, AgvCapabilities capabilities, FactsheetInfo factsheet,
                         AgvActuator& actuator, SnapshotFn snapshot, double state_interval_s)
    : identity_(std::move(identity)),
      capabilities_(std::move(capabilities)),
      factsheet_(std::move(factsheet)),
      actuator_(actuator),
      snapshot_(std::move(snapshot)),
      state_interval_s_(state_interval_s) {
  if (!(std::isfinite(state_interval_s_) && state_interval_s_ > 0.0 && state_interval_s_ <= kStateIntervalMaxS))
    throw std::invalid_argument("fleet state interval must be in (0, 30] s (VDA 5050 section 6.10)");
  (void)topic(Topic::kState);  // every level checked, naming the bad one
  if (link.client_id.empty()) link.client_id = identity_.manufacturer + "-" + identity_.serial_number;
  const Connection will{next_header(Topic::kConnection), ConnectionState::kConnectionBroken};
  client_ = std::make_unique<MqttClient>(
      link, MqttMessage{topic(Topic::kConnection), to_json(will).dump(), qos_of(Topic::kConnection), true});
}

AgvEndpoint::~AgvEndpoint() { shutdown(); }

std::string AgvEndpoint::topic(Topic t) const {
  return topic_for(identity_.interface_name, identity_.manufacturer, identity_.serial_number, t);
}

Header AgvEndpoint::next_header(Topic t) {
  Header h;
  {
    std::lock_guard lock(mutex_);
    h.header_id = header_ids_[t]++;
  }
  h.timestamp = iso8601_utc(unix_now_ns());
  h.manufacturer = identity_.manufacturer;
  h.serial_number = identity_.serial_number;
  return h;
}

void AgvEndpoint::start() {
  if (running_.exchange(true)) return;
  worker_ = std::thread([this] { worker_loop(); });
  client_->start({[this] { post([this] { on_connected(); }); },
                  [this](const std::string& t, const std::string& payload) {
                    post([this, t, payload] { on_message(t, payload); });
                  }});
}

void AgvEndpoint::shutdown() {
  if (!running_.exchange(false)) return;
  wake_.notify_all();
  if (worker_.joinable()) worker_.join();
  const Connection offline{next_header(Topic::kConnection), ConnectionState::kOffline};
  client_->stop(MqttMessage{topic(Topic::kConnection), to_json(offline).dump(), qos_of(Topic::kConnection), true});
}

void AgvEndpoint::post(Work work) {
  {
    std::lock_guard lock(mutex_);
    work_.push_back(std::move(work));
  }
  wake_.notify_all();
}

void AgvEndpoint::worker_loop() {
  // Every state attempt (an event's or the periodic one) restarts the interval.
  while (true) {
    Work work;
    {
      std::unique_lock lock(mutex_);
      const auto due = last_state_attempt_ + ms(state_interval_s_);
      wake_.wait_until(lock, due, [this] { return !work_.empty() || !running_.load(); });
      if (!running_.load()) return;
      if (!work_.empty()) {
        work = std::move(work_.front());
        work_.pop_front();
      } else if (std::chrono::steady_clock::now() < due) {
        continue;
      }
    }
    if (work)
      work();
    else
      publish_state();
  }
}

void AgvEndpoint::on_connected() {
  client_->subscribe(topic(Topic::kOrder), qos_of(Topic::kOrder));
  client_->subscribe(topic(Topic::kInstantActions), qos_of(Topic::kInstantActions));
  publish(Topic::kConnection, to_json(Connection{next_header(Topic::kConnection), ConnectionState::kOnline}));
  publish_factsheet();
  publish_state();
}

void AgvEndpoint::on_message(const std::string& t, const std::string& payload) {
  const auto malformed = [&](const char* which, std::string error, std::optional<std::uint32_t> header_id) {
    {
      std::lock_guard lock(mutex_);
      ++malformed_;
    }
    apply(MessageMalformed{which, std::move(error), header_id});
  };
  const auto ours = [&](const Header& h, const char* which) -> std::string {
    if (h.manufacturer != identity_.manufacturer || h.serial_number != identity_.serial_number)
      return std::string(which) + ": manufacturer/serialNumber '" + h.manufacturer + "/" + h.serial_number + "' are not this AGV's '" +
             identity_.manufacturer + "/" + identity_.serial_number + "'";
    return {};
  };
  if (t == topic(Topic::kOrder)) {
    auto d = decode_order(payload);
    if (!d) return malformed("order", d.error, d.header_id);
    if (auto e = ours(d.value->header, "order"); !e.empty()) return malformed("order", e, d.header_id);
    apply(OrderReceived{std::move(*d.value)});
  } else if (t == topic(Topic::kInstantActions)) {
    auto d = decode_instant_actions(payload);
    if (!d) return malformed("instantActions", d.error, d.header_id);
    if (auto e = ours(d.value->header, "instantActions"); !e.empty()) return malformed("instantActions", e, d.header_id);
    apply(InstantActionsReceived{std::move(*d.value)});
  }
}

void AgvEndpoint::apply(const AgvEvent& event) {
  AgvOutputs out;
  {
    std::lock_guard lock(mutex_);
    auto r = step(order_state_, event, capabilities_);
    order_state_ = std::move(r.state);
    out = std::move(r.outputs);
  }
  if (out.stop_running) actuator_.stop_running();
  if (out.start) actuator_.start(*out.start);
  if (out.publish_factsheet) publish_factsheet();
  if (out.publish_state) publish_state();
}

void AgvEndpoint::step_ended(StepEnded result) {
  post([this, r = std::move(result)] { apply(r); });
}

void AgvEndpoint::fault_cleared() {
  post([this] { apply(FaultCleared{}); });
}

void AgvEndpoint::publish_state_now() {
  post([this] { publish_state(); });
}

void AgvEndpoint::publish(Topic t, const nlohmann::json& body) {
  (void)client_->publish({topic(t), body.dump(), qos_of(t), retained(t)});  // a failure is counted in the link's health
}

void AgvEndpoint::publish_state() {
  State s;
  {
    std::lock_guard lock(mutex_);
    s = order_state_.report;
    last_state_attempt_ = std::chrono::steady_clock::now();
  }
  const AgvSnapshot snap = snapshot_ ? snapshot_() : AgvSnapshot{};
  s.header = next_header(Topic::kState);
  s.agv_position = snap.position;
  s.velocity = snap.velocity;
  s.battery_state = snap.battery;
  s.driving = snap.driving;
  s.safety_state = snap.safety;
  s.operating_mode = snap.operating_mode;
  publish(Topic::kState, to_json(s));
}

void AgvEndpoint::publish_factsheet() {
  FactsheetInfo f = factsheet_;
  f.header = next_header(Topic::kFactsheet);
  publish(Topic::kFactsheet, to_json(f));
}

AgvLinkHealth AgvEndpoint::health() const {
  AgvLinkHealth h;
  h.link = client_->health();
  std::lock_guard lock(mutex_);
  h.malformed = malformed_;
  return h;
}

AgvOrderState AgvEndpoint::order_state() const {
  std::lock_guard lock(mutex_);
  return order_state_;
}

}  // namespace platehand::drivers::vda5050
