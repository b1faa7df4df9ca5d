#include "drivers/sim/device_ends/instrument_server.hpp"

#include <stdexcept>

#include <nlohmann/json.hpp>

#include "drivers/hil_instrument/hil_instrument_json.hpp"
#include "drivers/hil_instrument/hil_instrument_protocol.hpp"
#include "drivers/sim/device_ends/http_listener.hpp"
// Last: <resolv.h> under httplib defines `_res`, which Eigen's headers use as a name.
#include <httplib.h>

namespace platehand::drivers::sim {

struct SimInstrumentServer::Server {
  httplib::Server http;
};

SimInstrumentServer::SimInstrumentServer(SimWorld& world, const SimInstrumentServerParams& params)
    : world_(world), server_(std::make_unique<Server>()) {
  for (const auto& i : world_.lab().instruments) {
    auto d = std::make_unique<SimInstrumentDriver>(world_, i.name, i.kind);
    if (d->configure() != hal::CallbackReturn::kSuccess || d->activate() != hal::CallbackReturn::kSuccess)
      throw std::runtime_error("instrument " + i.name + ": the simulated instrument refused to activate");
    instruments_[i.name] = std::move(d);
  }
  const std::string prefix(hil_instrument::kApiPrefix);
  auto json_answer = [](httplib::Response& res, int status, const std::string& body) {
    res.status = status;
    res.set_content(body, "application/json");
  };
  server_->http.Get(prefix + "/instruments", [this, json_answer](const httplib::Request&, httplib::Response& res) {
    ++requests_;
    nlohmann::json names = nlohmann::json::array();
    for (const auto& [name, d] : instruments_) names.push_back(name);
    json_answer(res, 200, nlohmann::json{{"instruments", names}}.dump());
  });
  server_->http.Get(prefix + R"(/instruments/([A-Za-z0-9_\-]+)/status)",
                    [this, json_answer](const httplib::Request& req, httplib::Response& res) {
                      ++requests_;
                      std::lock_guard lock(mutex_);
                      const auto it = instruments_.find(req.matches[1].str());
                      if (it == instruments_.end()) return json_answer(res, 404, R"({"error":"no such instrument"})");
                      const hal::InstrumentStatus s = it->second->status();
                      const double remaining_ms =
                          s.busy_until_ns > 0 ? static_cast<double>(s.busy_until_ns - world_.clock().now_ns()) * 1e-6 : 0.0;
                      json_answer(res, 200, hil_instrument::encode_status(s, remaining_ms));
                    });
  server_->http.Post(prefix + R"(/instruments/([A-Za-z0-9_\-]+)/([a-z_]+))",
                     [this, json_answer](const httplib::Request& req, httplib::Response& res) {
                       ++requests_;
                       const std::string name = req.matches[1].str(), call = req.matches[2].str();
                       std::lock_guard lock(mutex_);
                       const auto it = instruments_.find(name);
                       if (it == instruments_.end()) return json_answer(res, 404, R"({"error":"no such instrument"})");
                       SimInstrumentDriver& d = *it->second;
                       hal::InstrumentError e;
                       std::string why;
                       const bool prepare = call == "prepare_for_input" || call == "prepare_for_output";
                       const std::optional<int> position = prepare ? hil_instrument::decode_position(req.body, why) : 0;
                       if (!position)
                         return json_answer(res, 400, nlohmann::json{{"error", "bad_request"}, {"why", why}}.dump());
                       if (call == "prepare_for_input") e = d.prepare_for_input(*position);
                       else if (call == "labware_delivered") e = d.labware_delivered();
                       else if (call == "start_run") e = d.start_run();
                       else if (call == "prepare_for_output") e = d.prepare_for_output(*position);
                       else if (call == "labware_removed") e = d.labware_removed();
                       else if (call == "report_fault") e = d.report_fault();
                       else return json_answer(res, 404, R"({"error":"no such call"})");
                       ++calls_;
                       if (observer_) observer_(name, call);
                       json_answer(res, 200, hil_instrument::encode_call_answer(e));
                     });
  bound_port_ = listen_in_background(server_->http, params.bind_address, params.port, "the instrument interface", thread_);
}

SimInstrumentServer::~SimInstrumentServer() {
  stop_listening(server_->http, thread_);
}

void SimInstrumentServer::set_call_observer(std::function<void(const std::string&, const std::string&)> observer) {
  std::lock_guard lock(mutex_);
  observer_ = std::move(observer);
}

}  // namespace platehand::drivers::sim
