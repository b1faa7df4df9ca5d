#include "drivers/hil_instrument/hil_instrument_driver.hpp"

#include <algorithm>
#include <chrono>

#include <nlohmann/json.hpp>

#include "drivers/hil_instrument/hil_instrument_json.hpp"
// Last: <resolv.h> under httplib defines `_res`, which Eigen's headers use as a name.
#include <httplib.h>

namespace platehand::drivers::hil_instrument {

struct HilInstrumentDriver::Http {
  explicit Http(const HilInstrumentParams& p) : client(p.host, p.port) {
    const std::chrono::duration<double, std::milli> timeout(p.request_timeout_ms);
    client.set_connection_timeout(timeout);
    client.set_read_timeout(timeout);
    client.set_write_timeout(timeout);
  }
  httplib::Client client;
};

HilInstrumentDriver::HilInstrumentDriver(const HilInstrumentParams& params, std::string instrument, const rt::Clock& clock)
    : params_(params), instrument_(std::move(instrument)), clock_(clock) {}

HilInstrumentDriver::~HilInstrumentDriver() = default;

bool HilInstrumentDriver::request(bool post, const std::string& path, std::string& answer) {
  const std::string url = std::string(kApiPrefix) + path;
  httplib::Result r = post ? http_->client.Post(url, "{}", "application/json") : http_->client.Get(url);
  const std::string what = std::string(post ? "POST " : "GET ") + url + " at " + params_.host + ":" + std::to_string(params_.port);
  if (!r) {
    last_error_ = what + ": " + httplib::to_string(r.error());
    ++failed_requests_;
    return false;
  }
  if (r->status != 200) {
    last_error_ = what + ": HTTP " + std::to_string(r->status) + (r->body.empty() ? "" : " " + r->body.substr(0, 200));
    ++failed_requests_;
    return false;
  }
  answer = r->body;
  return true;
}

hal::CallbackReturn HilInstrumentDriver::on_configure() {
  http_ = std::make_unique<Http>(params_);
  std::string body;
  if (!request(false, "/instruments", body)) return hal::CallbackReturn::kFailure;
  const nlohmann::json j = nlohmann::json::parse(body, nullptr, false);
  if (!j.is_object() || !j.contains("instruments") || !j["instruments"].is_array()) {
    last_error_ = "GET /hil/v1/instruments: the answer has no instruments list";
    return hal::CallbackReturn::kFailure;
  }
  std::vector<std::string> names;
  for (const auto& n : j["instruments"])
    if (n.is_string()) names.push_back(n.get<std::string>());
  if (std::find(names.begin(), names.end(), instrument_) == names.end()) {
    std::string listed;
    for (const auto& n : names) listed += (listed.empty() ? "" : ", ") + n;
    last_error_ = "the HIL world at " + params_.host + ":" + std::to_string(params_.port) + " has no instrument '" +
                  instrument_ + "' (it has: " + listed + "): run it with the same lab file";
    return hal::CallbackReturn::kFailure;
  }
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn HilInstrumentDriver::on_cleanup() {
  http_.reset();
  return hal::CallbackReturn::kSuccess;
}

hal::InstrumentError HilInstrumentDriver::call(const char* name) {
  if (!http_) return hal::InstrumentError::kCommunication;
  std::string body;
  if (!request(true, "/instruments/" + instrument_ + "/" + name, body)) return hal::InstrumentError::kCommunication;
  std::string why;
  const auto e = decode_call_answer(body, why);
  if (!e) {
    last_error_ = std::string(name) + " of " + instrument_ + ": " + why;
    ++failed_requests_;
    return hal::InstrumentError::kCommunication;
  }
  return *e;
}

hal::InstrumentStatus HilInstrumentDriver::status() {
  hal::InstrumentStatus failed;
  failed.state = hal::InstrumentState::kFault;
  failed.last_error = hal::InstrumentError::kCommunication;
  if (!http_) return failed;
  std::string body;
  if (!request(false, "/instruments/" + instrument_ + "/status", body)) return failed;
  std::string why;
  const auto s = decode_status(body, why);
  if (!s) {
    last_error_ = "status of " + instrument_ + ": " + why;
    ++failed_requests_;
    return failed;
  }
  hal::InstrumentStatus out = s->status;
  out.busy_until_ns = s->busy_remaining_ms > 0.0 ? clock_.now_ns() + static_cast<std::int64_t>(s->busy_remaining_ms * 1e6) : 0;
  return out;
}

}  // namespace platehand::drivers::hil_instrument
