#pragma once
// VDA 5050 2.0.0: the interface between a master control and an AGV, JSON over MQTT.
// Source: VDA 5050 "Interface for the communication between automated guided vehicles
// (AGV) and a master control", version 2.0.0 (VDA/VDMA, github.com/VDA5050/VDA5050,
// VDA5050_EN.md), and its JSON schemas, kept here as data in schemas/ (MIT, notice there).
//
//   topics     interfaceName/majorVersion/manufacturer/serialNumber/topic   (section 6.3)
//              majorVersion "v2"; no level may be empty or hold '/', '$', '#' or '+'
//   subtopics  order, instantActions (master -> AGV); state, visualization, connection,
//              factsheet (AGV -> master)                                     (section 6.5)
//   QoS        0 for order, instantActions, state, factsheet, visualization; 1 for
//              connection, retained, with CONNECTIONBROKEN as the MQTT last will (6.2, 6.14)
//   header     headerId (uint32, per topic, +1 per message sent), timestamp (ISO 8601 UTC,
//              "2026-12-24T10:00:00.12Z"), version "2.0.0", manufacturer, serialNumber (6.4)
//   state      published on every relevant change and at least every 30 s (6.10)
//   rejection  validationError (malformed order), orderError (actions or fields the AGV
//              cannot perform, the fields as errorReferences), orderUpdateError (same orderId,
//              lower orderUpdateId); an order equal to the current one is ignored (6.6.4)
//   cancel     cancelOrder fails waiting actions, lets a running one end, then FINISHED;
//              with no order: FAILED and a noOrderToCancel warning naming the actionId (6.6.3)
//   actions    pick / drop (node or edge; stationName, loadId, loadType, lhd, stationType),
//              startPause / stopPause, stateRequest, factsheetRequest, cancelOrder (6.8)
//   actionStatus WAITING, INITIALIZING, RUNNING, PAUSED, FINISHED, FAILED (6.11). The 2.0.0
//              state.schema lists all but PAUSED: this AGV never reports PAUSED (pause stops
//              the next action from starting; a running pick or drop runs to its end, which
//              section 6.8.1 allows: "Actions can continue").
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace platehand::drivers::vda5050 {

inline constexpr const char* kProtocolVersion = "2.0.0";
inline constexpr const char* kMajorVersion = "v2";
inline constexpr double kStateIntervalMaxS = 30.0;  // section 6.10: "at the latest every 30s"

enum class Topic : std::uint8_t { kOrder, kInstantActions, kState, kVisualization, kConnection, kFactsheet };
const char* to_string(Topic topic) noexcept;      // the subtopic's name, "instantActions"
int qos_of(Topic topic) noexcept;                 // section 6.2
bool retained(Topic topic) noexcept;              // connection only

// "uagv/v2/platehand/r1/state". Throws std::invalid_argument naming the level that breaks
// section 6.3's rule (empty, or holding '/', '$', '#' or '+').
std::string topic_for(const std::string& interface_name, const std::string& manufacturer,
                      const std::string& serial_number, Topic topic);
// "" when `level` may be a topic level; else why not.
std::string topic_level_problem(std::string_view level);

enum class ActionStatus : std::uint8_t { kWaiting, kInitializing, kRunning, kPaused, kFinished, kFailed };
enum class BlockingType : std::uint8_t { kNone, kSoft, kHard };
enum class ErrorLevel : std::uint8_t { kWarning, kFatal };
enum class ConnectionState : std::uint8_t { kOnline, kOffline, kConnectionBroken };
enum class OperatingMode : std::uint8_t { kAutomatic, kSemiautomatic, kManual, kService, kTeachin };
enum class EStop : std::uint8_t { kAutoack, kManual, kRemote, kNone };

const char* to_string(ActionStatus v) noexcept;
const char* to_string(BlockingType v) noexcept;
const char* to_string(ErrorLevel v) noexcept;
const char* to_string(ConnectionState v) noexcept;
const char* to_string(OperatingMode v) noexcept;
const char* to_string(EStop v) noexcept;
std::optional<ActionStatus> parse_action_status(std::string_view text) noexcept;
std::optional<BlockingType> parse_blocking_type(std::string_view text) noexcept;
std::optional<ErrorLevel> parse_error_level(std::string_view text) noexcept;
std::optional<ConnectionState> parse_connection_state(std::string_view text) noexcept;
std::optional<OperatingMode> parse_operating_mode(std::string_view text) noexcept;
std::optional<EStop> parse_e_stop(std::string_view text) noexcept;

// Action types (section 6.8.1) and the parameter keys this AGV reads.
namespace action_type {
inline constexpr const char* kPick = "pick";
inline constexpr const char* kDrop = "drop";
// This AGV's own node action (section 6.8: a vehicle may offer actions of its own, listed
// in its factsheet): the station's instrument runs its process on the plate there, and the
// action is FINISHED when the run has ended well. The robot stays at the station meanwhile.
inline constexpr const char* kRun = "run";
inline constexpr const char* kCancelOrder = "cancelOrder";
inline constexpr const char* kStartPause = "startPause";
inline constexpr const char* kStopPause = "stopPause";
inline constexpr const char* kStateRequest = "stateRequest";
inline constexpr const char* kFactsheetRequest = "factsheetRequest";
}  // namespace action_type
namespace parameter_key {
inline constexpr const char* kStationName = "stationName";
inline constexpr const char* kLoadId = "loadId";
inline constexpr const char* kLoadType = "loadType";
inline constexpr const char* kStationType = "stationType";
inline constexpr const char* kLhd = "lhd";
}  // namespace parameter_key

// errorType values: the spec's (section 6.6) and this AGV's own for a failed pick, drop or run.
namespace error_type {
inline constexpr const char* kValidation = "validationError";
inline constexpr const char* kOrder = "orderError";
inline constexpr const char* kOrderUpdate = "orderUpdateError";
inline constexpr const char* kNoOrderToCancel = "noOrderToCancel";
inline constexpr const char* kInstantAction = "instantActionError";  // an instant action it does not offer
inline constexpr const char* kPick = "pickError";
inline constexpr const char* kDrop = "dropError";
inline constexpr const char* kRun = "runError";
}  // namespace error_type

// The load type of everything this AGV carries (factsheet loadSets, state loads).
inline constexpr const char* kLoadTypeMicroplate = "microplate";

}  // namespace platehand::drivers::vda5050
