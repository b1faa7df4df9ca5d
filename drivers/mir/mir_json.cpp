#include "drivers/mir/mir_json.hpp"

#include <cmath>

#include <nlohmann/json.hpp>
#include <openssl/evp.h>
#include <openssl/sha.h>

namespace platehand::drivers::mir {

namespace {
using nlohmann::json;

json parse(const std::string& body, const char* what) {
  json j = json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw MirJsonError(std::string(what) + ": the body is not JSON");
  return j;
}
const json& field(const json& j, const char* what, const char* key) {
  if (!j.is_object()) throw MirJsonError(std::string(what) + ": expected an object");
  const auto it = j.find(key);
  if (it == j.end()) throw MirJsonError(std::string(what) + ": no '" + key + "'");
  return *it;
}
double number(const json& j, const char* what, const char* key, double lo, double hi) {
  const json& v = field(j, what, key);
  if (!v.is_number()) throw MirJsonError(std::string(what) + ": '" + key + "' is not a number");
  const double d = v.get<double>();
  if (!std::isfinite(d) || d < lo || d > hi)
    throw MirJsonError(std::string(what) + ": '" + key + "' = " + std::to_string(d) + " is out of range");
  return d;
}
std::string text(const json& j, const char* what, const char* key) {
  const json& v = field(j, what, key);
  if (!v.is_string()) throw MirJsonError(std::string(what) + ": '" + key + "' is not a string");
  return v.get<std::string>();
}
long integer(const json& j, const char* what, const char* key) {
  const json& v = field(j, what, key);
  if (!v.is_number_integer()) throw MirJsonError(std::string(what) + ": '" + key + "' is not an integer");
  return v.get<long>();
}
}  // namespace

const char* to_string(MissionState s) noexcept {
  switch (s) {
    case MissionState::kPending: return "Pending";
    case MissionState::kExecuting: return "Executing";
    case MissionState::kDone: return "Done";
    case MissionState::kAborted: return "Aborted";
  }
  return "?";
}

MirStatus decode_status(const std::string& body) {
  const json j = parse(body, "GET /status");
  MirStatus s;
  s.state_id = static_cast<int>(integer(j, "GET /status", "state_id"));
  if (s.state_id < 1 || s.state_id > 20) throw MirJsonError("GET /status: 'state_id' = " + std::to_string(s.state_id) + " is unknown");
  s.state_text = text(j, "GET /status", "state_text");
  const json& p = field(j, "GET /status", "position");
  s.x_m = number(p, "GET /status position", "x", -1e4, 1e4);
  s.y_m = number(p, "GET /status position", "y", -1e4, 1e4);
  s.orientation_deg = number(p, "GET /status position", "orientation", -720.0, 720.0);
  s.battery_percentage = number(j, "GET /status", "battery_percentage", 0.0, 100.0);
  const json& q = field(j, "GET /status", "mission_queue_id");
  if (q.is_null()) s.mission_queue_id = -1;
  else if (q.is_number_integer()) s.mission_queue_id = q.get<long>();
  else throw MirJsonError("GET /status: 'mission_queue_id' is neither null nor an integer");
  const json& errors = field(j, "GET /status", "errors");
  if (!errors.is_array()) throw MirJsonError("GET /status: 'errors' is not a list");
  for (const json& e : errors) {
    if (!e.is_object()) throw MirJsonError("GET /status: an entry of 'errors' is not an object");
    const std::string code = e.contains("code") && e["code"].is_number_integer() ? std::to_string(e["code"].get<long>()) : "?";
    const std::string description = e.contains("description") && e["description"].is_string() ? e["description"].get<std::string>() : "";
    s.errors.push_back(code + ": " + description);
  }
  return s;
}

std::vector<MirMission> decode_missions(const std::string& body) {
  const json j = parse(body, "GET /missions");
  if (!j.is_array()) throw MirJsonError("GET /missions: expected a list");
  std::vector<MirMission> out;
  for (const json& m : j) out.push_back({text(m, "GET /missions entry", "guid"), text(m, "GET /missions entry", "name")});
  return out;
}

long decode_queued_id(const std::string& body) {
  const json j = parse(body, "POST /mission_queue");
  const long id = integer(j, "POST /mission_queue", "id");
  if (id < 0) throw MirJsonError("POST /mission_queue: 'id' is negative");
  return id;
}

MissionQueueEntry decode_queue_entry(const std::string& body) {
  const json j = parse(body, "GET /mission_queue/{id}");
  MissionQueueEntry e;
  e.id = integer(j, "GET /mission_queue/{id}", "id");
  const std::string state = text(j, "GET /mission_queue/{id}", "state");
  if (state == "Pending") e.state = MissionState::kPending;
  else if (state == "Executing") e.state = MissionState::kExecuting;
  else if (state == "Done") e.state = MissionState::kDone;
  else if (state == "Aborted" || state == "Abort" || state == "Failed") e.state = MissionState::kAborted;
  else throw MirJsonError("GET /mission_queue/{id}: 'state' = '" + state + "' is unknown");
  if (j.contains("message") && j["message"].is_string()) e.message = j["message"].get<std::string>();
  return e;
}

std::string encode_status(const MirStatus& s) {
  json errors = json::array();
  for (const std::string& e : s.errors) {
    const auto colon = e.find(':');
    errors.push_back({{"code", colon == std::string::npos ? 0 : std::atol(e.substr(0, colon).c_str())},
                      {"description", colon == std::string::npos ? e : e.substr(colon + 2)},
                      {"module", "platehand-sim"}});
  }
  json j = {{"state_id", s.state_id},
            {"state_text", s.state_text},
            {"position", {{"x", s.x_m}, {"y", s.y_m}, {"orientation", s.orientation_deg}}},
            {"battery_percentage", s.battery_percentage},
            {"errors", errors}};
  j["mission_queue_id"] = s.mission_queue_id < 0 ? json(nullptr) : json(s.mission_queue_id);
  return j.dump();
}

std::string encode_missions(const std::vector<MirMission>& missions) {
  json j = json::array();
  for (const auto& m : missions) j.push_back({{"guid", m.guid}, {"name", m.name}, {"url", "/v2.0.0/missions/" + m.guid}});
  return j.dump();
}

std::string encode_queue_entry(const MissionQueueEntry& e) {
  json j = {{"id", e.id}, {"state", to_string(e.state)}};
  if (!e.message.empty()) j["message"] = e.message;
  return j.dump();
}

std::string encode_mission_request(const std::string& guid) {
  return json{{"mission_id", guid}, {"parameters", json::array()}}.dump();
}

std::string basic_auth_header(const std::string& user, const std::string& password) {
  unsigned char digest[SHA256_DIGEST_LENGTH];
  unsigned int length = 0;
  EVP_Digest(password.data(), password.size(), digest, &length, EVP_sha256(), nullptr);
  static const char* kHex = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex += kHex[digest[i] >> 4];
    hex += kHex[digest[i] & 15];
  }
  const std::string plain = user + ":" + hex;
  std::string b64(4 * ((plain.size() + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(b64.data()),
                                reinterpret_cast<const unsigned char*>(plain.data()), static_cast<int>(plain.size()));
  b64.resize(static_cast<std::size_t>(n));
  return "Basic " + b64;
}

}  // namespace platehand::drivers::mir
