#pragma once
// Component lifecycle in the manner of ros2_control: unconfigured -> inactive -> active,
// plus error handling and a final state. All transitions are non-RT; only read()/write()
// of an active component run in the cycle.
//
//   unconfigured  Constructed; parameters parsed. No device is opened and nothing is
//                 powered by us. A driver may only validate its parameters.
//   inactive      on_configure() opened the device (socket, bus, file) and checked it
//                 answers; it streams nothing to actuators. An arm is not commanded; a
//                 sensor may be read for diagnostics. The device keeps its own state
//                 (brakes on, gripper where it is).
//   active        on_activate() started the streams: read() returns fresh samples and
//                 write() reaches the actuator, every cycle. Only here may a driver move
//                 anything.
//   finalized     shutdown() released everything; no call but destruction is valid.
//
// When a transition's hook returns kError, or the owner calls handle_error() after a
// read()/write() returned kError, on_error() runs: it must leave the device safe (stop
// streaming, hold or brake) and return kSuccess to land in unconfigured, from where
// configure() can be tried again, or kFailure/kError to land in finalized.
#include <cstdint>
#include <string>

namespace platehand::hal {

enum class LifecycleState : std::uint8_t { kUnconfigured, kInactive, kActive, kFinalized };
enum class [[nodiscard]] CallbackReturn : std::uint8_t { kSuccess, kFailure, kError };

const char* to_string(LifecycleState state) noexcept;

class LifecycleComponent {
 public:
  virtual ~LifecycleComponent() = default;

  // Non-RT. Each returns kFailure if called from the wrong state; the state then stays.
  CallbackReturn configure();
  CallbackReturn activate();
  CallbackReturn deactivate();
  CallbackReturn cleanup();
  CallbackReturn shutdown();      // from any state but finalized
  CallbackReturn handle_error();  // runs on_error(); see the table above

  LifecycleState lifecycle_state() const noexcept { return lifecycle_state_; }
  bool is_active() const noexcept { return lifecycle_state_ == LifecycleState::kActive; }
  // Non-RT. Why the last transition (or request) failed, in words, so that whoever brought
  // the component up can say it; "" when it keeps no reason.
  virtual std::string last_error() const { return {}; }

 protected:
  // Overridable hooks; default to success.
  virtual CallbackReturn on_configure() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_activate() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_deactivate() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_cleanup() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_shutdown() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_error() { return CallbackReturn::kSuccess; }

 private:
  CallbackReturn transition(LifecycleState to, CallbackReturn result);
  LifecycleState lifecycle_state_ = LifecycleState::kUnconfigured;
};

}  // namespace platehand::hal
