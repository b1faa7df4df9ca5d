#include "hal/lifecycle.hpp"

#include "hal/types.hpp"

namespace platehand::hal {

const char* to_string(ReturnType value) noexcept {
  switch (value) {
    case ReturnType::kOk: return "OK";
    case ReturnType::kError: return "ERROR";
    case ReturnType::kDeactivate: return "DEACTIVATE";
  }
  return "?";
}

const char* to_string(LifecycleState state) noexcept {
  switch (state) {
    case LifecycleState::kUnconfigured: return "unconfigured";
    case LifecycleState::kInactive: return "inactive";
    case LifecycleState::kActive: return "active";
    case LifecycleState::kFinalized: return "finalized";
  }
  return "?";
}

namespace {
CallbackReturn transition(LifecycleState& state, LifecycleState from, LifecycleState to,
                          CallbackReturn result) {
  if (result == CallbackReturn::kSuccess) state = to;
  (void)from;
  return result;
}
}  // namespace

CallbackReturn LifecycleComponent::configure() {
  if (lifecycle_state_ != LifecycleState::kUnconfigured) return CallbackReturn::kFailure;
  return transition(lifecycle_state_, LifecycleState::kUnconfigured, LifecycleState::kInactive,
                    on_configure());
}
CallbackReturn LifecycleComponent::activate() {
  if (lifecycle_state_ != LifecycleState::kInactive) return CallbackReturn::kFailure;
  return transition(lifecycle_state_, LifecycleState::kInactive, LifecycleState::kActive,
                    on_activate());
}
CallbackReturn LifecycleComponent::deactivate() {
  if (lifecycle_state_ != LifecycleState::kActive) return CallbackReturn::kFailure;
  return transition(lifecycle_state_, LifecycleState::kActive, LifecycleState::kInactive,
                    on_deactivate());
}
CallbackReturn LifecycleComponent::cleanup() {
  if (lifecycle_state_ != LifecycleState::kInactive) return CallbackReturn::kFailure;
  return transition(lifecycle_state_, LifecycleState::kInactive, LifecycleState::kUnconfigured,
                    on_cleanup());
}

}  // namespace platehand::hal
