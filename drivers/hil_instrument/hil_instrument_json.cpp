#include "drivers/hil_instrument/hil_instrument_json.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

namespace platehand::drivers::hil_instrument {

namespace {
std::optional<nlohmann::json> parse_object(const std::string& body, std::string& why) {
  nlohmann::json j = nlohmann::json::parse(body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) {
    why = "the body is not JSON";
    return std::nullopt;
  }
  if (!j.is_object()) {
    why = "the body is not a JSON object";
    return std::nullopt;
  }
  return j;
}
}  // namespace

std::optional<hal::InstrumentState> state_from_string(const std::string& text) noexcept {
  for (auto s : {hal::InstrumentState::kIdle, hal::InstrumentState::kReadyForInput, hal::InstrumentState::kLoaded,
                 hal::InstrumentState::kRunning, hal::InstrumentState::kReadyForOutput, hal::InstrumentState::kFault})
    if (text == hal::to_string(s)) return s;
  return std::nullopt;
}

std::optional<hal::InstrumentError> error_from_string(const std::string& text) noexcept {
  for (auto e : {hal::InstrumentError::kNone, hal::InstrumentError::kWrongState, hal::InstrumentError::kNoLabware,
                 hal::InstrumentError::kCommunication, hal::InstrumentError::kNoSuchPosition})
    if (text == hal::to_string(e)) return e;
  return std::nullopt;
}

std::string encode_status(const hal::InstrumentStatus& s, double busy_remaining_ms) {
  return nlohmann::json{{"state", hal::to_string(s.state)},
                        {"busy", s.busy},
                        {"busy_remaining_ms", std::max(0.0, busy_remaining_ms)},
                        {"last_error", hal::to_string(s.last_error)},
                        {"slots_full", s.slots_full}}
      .dump();
}

std::string encode_position(int position) { return nlohmann::json{{"position", position}}.dump(); }

std::optional<int> decode_position(const std::string& body, std::string& why) {
  if (body.empty()) return 0;
  const auto j = parse_object(body, why);
  if (!j) return std::nullopt;
  const auto pos = j->find("position");
  if (pos == j->end()) return 0;
  if (!pos->is_number_integer() || pos->get<std::int64_t>() < 0 || pos->get<std::int64_t>() >= hal::kMaxInstrumentSlots) {
    why = "position: must be an integer 0.." + std::to_string(hal::kMaxInstrumentSlots - 1);
    return std::nullopt;
  }
  return static_cast<int>(pos->get<std::int64_t>());
}

std::string encode_call_answer(hal::InstrumentError error) { return nlohmann::json{{"error", hal::to_string(error)}}.dump(); }

std::optional<WireStatus> decode_status(const std::string& body, std::string& why) {
  const auto j = parse_object(body, why);
  if (!j) return std::nullopt;
  WireStatus out;
  const auto state = j->find("state");
  if (state == j->end() || !state->is_string()) {
    why = "state: missing or not a string";
    return std::nullopt;
  }
  const auto s = state_from_string(state->get<std::string>());
  if (!s) {
    why = "state: unknown state '" + state->get<std::string>() + "'";
    return std::nullopt;
  }
  out.status.state = *s;
  const auto busy = j->find("busy");
  if (busy == j->end() || !busy->is_boolean()) {
    why = "busy: missing or not a boolean";
    return std::nullopt;
  }
  out.status.busy = busy->get<bool>();
  const auto remaining = j->find("busy_remaining_ms");
  if (remaining == j->end() || !remaining->is_number()) {
    why = "busy_remaining_ms: missing or not a number";
    return std::nullopt;
  }
  out.busy_remaining_ms = remaining->get<double>();
  if (!std::isfinite(out.busy_remaining_ms) || out.busy_remaining_ms < 0.0 || out.busy_remaining_ms > 86'400'000.0) {
    why = "busy_remaining_ms: must be 0..86400000";
    return std::nullopt;
  }
  const auto error = j->find("last_error");
  if (error == j->end() || !error->is_string()) {
    why = "last_error: missing or not a string";
    return std::nullopt;
  }
  const auto e = error_from_string(error->get<std::string>());
  if (!e) {
    why = "last_error: unknown error '" + error->get<std::string>() + "'";
    return std::nullopt;
  }
  out.status.last_error = *e;
  if (const auto full = j->find("slots_full"); full != j->end()) {
    if (!full->is_number_unsigned() && !(full->is_number_integer() && full->get<std::int64_t>() >= 0)) {
      why = "slots_full: not a non-negative integer";
      return std::nullopt;
    }
    out.status.slots_full = full->get<std::uint64_t>();
  }
  return out;
}

std::optional<hal::InstrumentError> decode_call_answer(const std::string& body, std::string& why) {
  const auto j = parse_object(body, why);
  if (!j) return std::nullopt;
  const auto error = j->find("error");
  if (error == j->end() || !error->is_string()) {
    why = "error: missing or not a string";
    return std::nullopt;
  }
  const auto e = error_from_string(error->get<std::string>());
  if (!e) why = "error: unknown error '" + error->get<std::string>() + "'";
  return e;
}

}  // namespace platehand::drivers::hil_instrument
