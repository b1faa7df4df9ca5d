#pragma once
// Component lifecycle in the manner of ros2_control: unconfigured -> inactive -> active.
// All transitions are non-RT; only read()/write() of an active component run in the cycle.
#include <cstdint>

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

  LifecycleState lifecycle_state() const noexcept { return lifecycle_state_; }
  bool is_active() const noexcept { return lifecycle_state_ == LifecycleState::kActive; }

 protected:
  // Overridable hooks; default to success.
  virtual CallbackReturn on_configure() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_activate() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_deactivate() { return CallbackReturn::kSuccess; }
  virtual CallbackReturn on_cleanup() { return CallbackReturn::kSuccess; }

 private:
  LifecycleState lifecycle_state_ = LifecycleState::kUnconfigured;
};

}  // namespace platehand::hal
