#include "drivers/vda5050/vda5050_protocol.hpp"

#include <array>
#include <stdexcept>

namespace platehand::drivers::vda5050 {

namespace {
template <typename E, std::size_t N>
std::optional<E> parse_from(const std::array<const char*, N>& names, std::string_view text) noexcept {
  for (std::size_t i = 0; i < N; ++i)
    if (text == names[i]) return static_cast<E>(i);
  return std::nullopt;
}
constexpr std::array<const char*, 6> kTopicNames = {"order", "instantActions", "state", "visualization", "connection",
                                                    "factsheet"};
constexpr std::array<const char*, 6> kActionStatusNames = {"WAITING", "INITIALIZING", "RUNNING", "PAUSED", "FINISHED", "FAILED"};
constexpr std::array<const char*, 3> kBlockingTypeNames = {"NONE", "SOFT", "HARD"};
constexpr std::array<const char*, 2> kErrorLevelNames = {"WARNING", "FATAL"};
constexpr std::array<const char*, 3> kConnectionStateNames = {"ONLINE", "OFFLINE", "CONNECTIONBROKEN"};
constexpr std::array<const char*, 5> kOperatingModeNames = {"AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE", "TEACHIN"};
constexpr std::array<const char*, 4> kEStopNames = {"AUTOACK", "MANUAL", "REMOTE", "NONE"};
}  // namespace

const char* to_string(Topic topic) noexcept { return kTopicNames[static_cast<std::size_t>(topic)]; }
int qos_of(Topic topic) noexcept { return topic == Topic::kConnection ? 1 : 0; }
bool retained(Topic topic) noexcept { return topic == Topic::kConnection; }

std::string topic_level_problem(std::string_view level) {
  if (level.empty()) return "is empty";
  for (const char c : level)
    if (c == '/' || c == '$' || c == '#' || c == '+') return std::string("holds '") + c + "'";
  return {};
}

std::string topic_for(const std::string& interface_name, const std::string& manufacturer,
                      const std::string& serial_number, Topic topic) {
  const std::pair<const char*, const std::string*> levels[] = {
      {"interfaceName", &interface_name}, {"manufacturer", &manufacturer}, {"serialNumber", &serial_number}};
  for (const auto& [name, value] : levels) {
    const std::string problem = topic_level_problem(*value);
    if (!problem.empty()) throw std::invalid_argument(std::string("VDA 5050 topic level ") + name + " '" + *value + "' " + problem);
  }
  std::string out = interface_name;
  out.append("/").append(kMajorVersion).append("/").append(manufacturer).append("/").append(serial_number);
  out.append("/").append(to_string(topic));
  return out;
}

const char* to_string(ActionStatus v) noexcept { return kActionStatusNames[static_cast<std::size_t>(v)]; }
const char* to_string(BlockingType v) noexcept { return kBlockingTypeNames[static_cast<std::size_t>(v)]; }
const char* to_string(ErrorLevel v) noexcept { return kErrorLevelNames[static_cast<std::size_t>(v)]; }
const char* to_string(ConnectionState v) noexcept { return kConnectionStateNames[static_cast<std::size_t>(v)]; }
const char* to_string(OperatingMode v) noexcept { return kOperatingModeNames[static_cast<std::size_t>(v)]; }
const char* to_string(EStop v) noexcept { return kEStopNames[static_cast<std::size_t>(v)]; }
std::optional<ActionStatus> parse_action_status(std::string_view t) noexcept { return parse_from<ActionStatus>(kActionStatusNames, t); }
std::optional<BlockingType> parse_blocking_type(std::string_view t) noexcept { return parse_from<BlockingType>(kBlockingTypeNames, t); }
std::optional<ErrorLevel> parse_error_level(std::string_view t) noexcept { return parse_from<ErrorLevel>(kErrorLevelNames, t); }
std::optional<ConnectionState> parse_connection_state(std::string_view t) noexcept {
  return parse_from<ConnectionState>(kConnectionStateNames, t);
}
std::optional<OperatingMode> parse_operating_mode(std::string_view t) noexcept { return parse_from<OperatingMode>(kOperatingModeNames, t); }
std::optional<EStop> parse_e_stop(std::string_view t) noexcept { return parse_from<EStop>(kEStopNames, t); }

}  // namespace platehand::drivers::vda5050
