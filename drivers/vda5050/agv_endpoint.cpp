#include "drivers/vda5050/agv_endpoint.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <stdexcept>

#include <mqtt/async_client.h>

namespace platehand::drivers::vda5050 {

namespace {
std::int64_t unix_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}
std::chrono::milliseconds ms(double seconds) { return std::chrono::milliseconds(static_cast<std::int64_t>(seconds * 1e3)); }
}  // namespace

struct AgvEndpoint::Client {
  Client(const std::string& uri, const std::string& id) : client(uri, id) {}
  mqtt::async_client client;
  mqtt::connect_options options;
};

AgvEndpoint::AgvEndpoint(MqttLinkConfig link, AgvIdentity identity, AgvCapabilities capabilities, FactsheetInfo factsheet,
                         AgvActuator& actuator, SnapshotFn snapshot, double state_interval_s)
    : link_(std::move(link)),
      identity_(std::move(identity)),
      capabilities_(std::move(capabilities)),
      factsheet_(std::move(factsheet)),
      actuator_(actuator),
      snapshot_(std::move(snapshot)),
      state_interval_s_(state_interval_s) {
  const bool tls = link_.broker_uri.rfind("ssl://", 0) == 0;
  if (!tls && link_.broker_uri.rfind("tcp://", 0) != 0)
    throw std::invalid_argument("fleet broker '" + link_.broker_uri + "': the URL must start with tcp:// or ssl://");
  if (link_.broker_uri.find(':', 6) == std::string::npos)
    throw std::invalid_argument("fleet broker '" + link_.broker_uri + "': give the port (tcp://host:1883)");
  for (const auto& [name, file] : {std::pair{"ca_file", &link_.ca_file}, {"cert_file", &link_.cert_file}, {"key_file", &link_.key_file}}) {
    if (file->empty()) continue;
    if (!tls) throw std::invalid_argument(std::string("fleet ") + name + ": TLS files need an ssl:// broker");
    if (!std::filesystem::is_regular_file(*file)) throw std::invalid_argument(std::string("fleet ") + name + " '" + *file + "' is not a file");
  }
  if (link_.cert_file.empty() != link_.key_file.empty())
    throw std::invalid_argument("fleet cert_file and key_file: give both or neither");
  if (!(std::isfinite(link_.keepalive_s) && link_.keepalive_s >= 1.0))
    throw std::invalid_argument("fleet keepalive_s must be at least 1 s");
  if (!(std::isfinite(state_interval_s_) && state_interval_s_ > 0.0 && state_interval_s_ <= kStateIntervalMaxS))
    throw std::invalid_argument("fleet state interval must be in (0, 30] s (VDA 5050 section 6.10)");
  (void)topic(Topic::kState);  // every level checked, naming the bad one
  if (link_.client_id.empty()) link_.client_id = identity_.manufacturer + "-" + identity_.serial_number;

  client_ = std::make_unique<Client>(link_.broker_uri, link_.client_id);
  mqtt::connect_options& o = client_->options;
  o.set_mqtt_version(MQTTVERSION_3_1_1);  // the spec's minimum (section 4)
  o.set_clean_session(true);
  o.set_keep_alive_interval(std::chrono::seconds(static_cast<int>(link_.keepalive_s)));
  o.set_connect_timeout(std::chrono::seconds(std::max(1, static_cast<int>(link_.connect_timeout_s))));
  o.set_automatic_reconnect(std::chrono::seconds(1), std::chrono::seconds(std::max(1, static_cast<int>(link_.reconnect_max_s))));
  if (!link_.username.empty()) o.set_user_name(link_.username);
  if (!link_.password.empty()) o.set_password(link_.password);
  if (tls) {
    mqtt::ssl_options ssl;
    if (!link_.ca_file.empty()) ssl.set_trust_store(link_.ca_file);
    if (!link_.cert_file.empty()) ssl.set_key_store(link_.cert_file);
    if (!link_.key_file.empty()) ssl.set_private_key(link_.key_file);
    ssl.set_enable_server_cert_auth(true);
    ssl.set_verify(true);
    o.set_ssl(ssl);
  }
  const Connection will{next_header(Topic::kConnection), ConnectionState::kConnectionBroken};
  o.set_will_message(mqtt::message(topic(Topic::kConnection), to_json(will).dump(), qos_of(Topic::kConnection), true));

  client_->client.set_connected_handler([this](const std::string&) { post([this] { on_connected(); }); });
  client_->client.set_connection_lost_handler([this](const std::string& cause) {
    std::lock_guard lock(mutex_);
    health_.connected = false;
    ++health_.connection_losses;
    health_.last_error = "connection lost" + (cause.empty() ? std::string() : ": " + cause);
  });
  client_->client.set_message_callback([this](mqtt::const_message_ptr m) {
    if (!m) return;
    std::string t = m->get_topic();
    std::string payload = m->to_string();
    post([this, t = std::move(t), payload = std::move(payload)] { on_message(t, payload); });
  });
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
  connector_ = std::thread([this] { connect_loop(); });
}

void AgvEndpoint::shutdown() {
  if (!running_.exchange(false)) return;
  wake_.notify_all();
  if (connector_.joinable()) connector_.join();
  if (worker_.joinable()) worker_.join();
  try {
    if (client_->client.is_connected()) {
      const Connection offline{next_header(Topic::kConnection), ConnectionState::kOffline};
      client_->client.publish(mqtt::make_message(topic(Topic::kConnection), to_json(offline).dump(), qos_of(Topic::kConnection), true))
          ->wait_for(std::chrono::seconds(2));
      client_->client.disconnect()->wait_for(std::chrono::seconds(2));
    }
  } catch (const mqtt::exception& e) {
    std::lock_guard lock(mutex_);
    health_.last_error = std::string("shutdown: ") + e.what();
  }
}

void AgvEndpoint::post(Work work) {
  {
    std::lock_guard lock(mutex_);
    work_.push_back(std::move(work));
  }
  wake_.notify_all();
}

void AgvEndpoint::connect_loop() {
  double backoff_s = 1.0;
  while (running_.load()) {
    try {
      client_->client.connect(client_->options)->wait_for(ms(link_.connect_timeout_s + 1.0));
      if (client_->client.is_connected()) return;  // Paho reconnects from here on
    } catch (const mqtt::exception& e) {
      std::lock_guard lock(mutex_);
      health_.last_error = std::string("connect to ") + link_.broker_uri + ": " + e.what();
    }
    std::unique_lock lock(mutex_);
    wake_.wait_for(lock, ms(backoff_s), [this] { return !running_.load(); });
    backoff_s = std::min(backoff_s * 2.0, link_.reconnect_max_s);
  }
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
  {
    std::lock_guard lock(mutex_);
    health_.connected = true;
    ++health_.connects;
  }
  try {
    client_->client.subscribe(topic(Topic::kOrder), qos_of(Topic::kOrder));
    client_->client.subscribe(topic(Topic::kInstantActions), qos_of(Topic::kInstantActions));
  } catch (const mqtt::exception& e) {
    std::lock_guard lock(mutex_);
    health_.last_error = std::string("subscribe: ") + e.what();
  }
  publish_connection(ConnectionState::kOnline);
  publish_factsheet();
  publish_state();
}

void AgvEndpoint::on_message(const std::string& t, const std::string& payload) {
  {
    std::lock_guard lock(mutex_);
    ++health_.received;
  }
  const auto malformed = [&](const char* which, std::string error, std::optional<std::uint32_t> header_id) {
    {
      std::lock_guard lock(mutex_);
      ++health_.malformed;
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
  try {
    client_->client.publish(mqtt::make_message(topic(t), body.dump(), qos_of(t), retained(t)));
    std::lock_guard lock(mutex_);
    ++health_.published;
  } catch (const mqtt::exception& e) {
    std::lock_guard lock(mutex_);
    ++health_.publish_failures;
    health_.last_error = std::string("publish ") + to_string(t) + ": " + e.what();
  }
}

void AgvEndpoint::publish_state() {
  State s;
  {
    std::lock_guard lock(mutex_);
    s = order_state_.report;
  }
  {
    std::lock_guard lock(mutex_);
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

void AgvEndpoint::publish_connection(ConnectionState state) {
  publish(Topic::kConnection, to_json(Connection{next_header(Topic::kConnection), state}));
}

AgvLinkHealth AgvEndpoint::health() const {
  std::lock_guard lock(mutex_);
  AgvLinkHealth h = health_;
  h.connected = h.connected && client_->client.is_connected();
  return h;
}

AgvOrderState AgvEndpoint::order_state() const {
  std::lock_guard lock(mutex_);
  return order_state_;
}

}  // namespace platehand::drivers::vda5050
