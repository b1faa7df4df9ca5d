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

bool HilInstrumentDriver::request(bool post, const std::string& path, std::string& answer, const std::string& body) {
  const std::string url = std::string(kApiPrefix) + path;
  last_request_ns_ = clock_.now_ns();
  httplib::Result r = post ? http_->client.Post(url, body, "application/json") : http_->client.Get(url);
  const std::string what = std::string(post ? "POST " : "GET ") + url + " at " + params_.host + ":" + std::to_string(params_.port);
  if (!r || r->status != 200) {
    last_error_ = !r ? what + ": " + httplib::to_string(r.error())
                     : what + ": HTTP " + std::to_string(r->status) + (r->body.empty() ? "" : " " + r->body.substr(0, 200));
    ++failed_requests_;
    ++failed_in_a_row_;
    return false;
  }
  failed_in_a_row_ = 0;
  last_answer_ns_ = clock_.now_ns();
  answer = r->body;
  return true;
}

hal::LinkHealth HilInstrumentDriver::health() {
  const std::int64_t now = clock_.now_ns();
  if (http_ && now - last_request_ns_ >= static_cast<std::int64_t>(kIdlePollS * 1e9)) (void)status();
  hal::LinkHealth h;
  h.failed_requests_in_a_row = static_cast<std::uint32_t>(failed_in_a_row_);
  h.silent_s = last_answer_ns_ > 0 ? static_cast<double>(now - last_answer_ns_) * 1e-9 : 0.0;
  if (!http_ || !is_active()) {
    h.ok = false;
    h.set_cause("the instrument driver is not active");
  } else if (failed_in_a_row_ >= kMaxFailedRequests || h.silent_s >= kLinkLostAfterS) {
    h.ok = false;
    h.set_cause(instrument_ + " link lost: " + std::to_string(failed_in_a_row_) + " failed requests in a row, no answer for " +
                std::to_string(static_cast<int>(h.silent_s)) + " s (bound: " + std::to_string(kMaxFailedRequests) +
                " requests or " + std::to_string(static_cast<int>(kLinkLostAfterS)) + " s): " + last_error_);
  }
  return h;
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

hal::InstrumentError HilInstrumentDriver::call(const char* name, int position) {
  if (!http_) return hal::InstrumentError::kCommunication;
  if (position >= hal::kMaxInstrumentSlots) return hal::InstrumentError::kNoSuchPosition;
  std::string body;
  if (!request(true, "/instruments/" + instrument_ + "/" + name, body, position >= 0 ? encode_position(position) : "{}"))
    return hal::InstrumentError::kCommunication;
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
