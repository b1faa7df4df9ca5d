#pragma once
// MiR REST bodies to and from plain data, for the driver and the simulated MiR. Every
// decoder checks types, finiteness and ranges and names the field it refused. Non-RT.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace platehand::drivers::mir {

struct MirStatus {
  int state_id = 0;
  std::string state_text;
  double x_m = 0.0, y_m = 0.0, orientation_deg = 0.0;
  double battery_percentage = 0.0;
  long mission_queue_id = -1;  // -1: none (null)
  std::vector<std::string> errors;  // "code: description"
};

struct MirMission {
  std::string guid;
  std::string name;
};

enum class MissionState { kPending, kExecuting, kDone, kAborted };
const char* to_string(MissionState state) noexcept;

struct MissionQueueEntry {
  long id = 0;
  MissionState state = MissionState::kPending;
  std::string message;  // MiR's text for an aborted mission, when it sends one
};

// A refusal: which field and why. Thrown by the decoders.
class MirJsonError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

MirStatus decode_status(const std::string& body);
std::vector<MirMission> decode_missions(const std::string& body);
long decode_queued_id(const std::string& body);  // POST /mission_queue's answer
MissionQueueEntry decode_queue_entry(const std::string& body);

std::string encode_status(const MirStatus& status);
std::string encode_missions(const std::vector<MirMission>& missions);
std::string encode_queue_entry(const MissionQueueEntry& entry);
std::string encode_mission_request(const std::string& mission_guid);
// "Basic " + base64(user ":" sha256hex(password)), as the robot's web interface makes it.
std::string basic_auth_header(const std::string& user, const std::string& password);

}  // namespace platehand::drivers::mir
