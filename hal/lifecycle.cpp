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

CallbackReturn LifecycleComponent::transition(LifecycleState to, CallbackReturn result) {
  if (result == CallbackReturn::kSuccess) lifecycle_state_ = to;
  else if (result == CallbackReturn::kError) (void)handle_error();
  return result;
}

CallbackReturn LifecycleComponent::configure() {
  if (lifecycle_state_ != LifecycleState::kUnconfigured) return CallbackReturn::kFailure;
  return transition(LifecycleState::kInactive, on_configure());
}
CallbackReturn LifecycleComponent::activate() {
  if (lifecycle_state_ != LifecycleState::kInactive) return CallbackReturn::kFailure;
  return transition(LifecycleState::kActive, on_activate());
}
CallbackReturn LifecycleComponent::deactivate() {
  if (lifecycle_state_ != LifecycleState::kActive) return CallbackReturn::kFailure;
  return transition(LifecycleState::kInactive, on_deactivate());
}
CallbackReturn LifecycleComponent::cleanup() {
  if (lifecycle_state_ != LifecycleState::kInactive) return CallbackReturn::kFailure;
  return transition(LifecycleState::kUnconfigured, on_cleanup());
}

CallbackReturn LifecycleComponent::shutdown() {
  if (lifecycle_state_ == LifecycleState::kFinalized) return CallbackReturn::kFailure;
  if (lifecycle_state_ == LifecycleState::kActive) (void)on_deactivate();
  const CallbackReturn r = on_shutdown();
  lifecycle_state_ = LifecycleState::kFinalized;  // whatever the hook said: nothing is valid after it
  return r;
}

CallbackReturn LifecycleComponent::handle_error() {
  if (lifecycle_state_ == LifecycleState::kFinalized) return CallbackReturn::kFailure;
  const CallbackReturn r = on_error();
  lifecycle_state_ = r == CallbackReturn::kSuccess ? LifecycleState::kUnconfigured : LifecycleState::kFinalized;
  return r;
}

}  // namespace platehand::hal
