#pragma once
// The controller's names for the touch parameters, which the configuration owns
// (config/touch_params.hpp): config sits below fsm and must not include it.
#include "config/touch_params.hpp"

namespace platehand::fsm {
using config::ContactDetectorParams;
using config::TouchParams;
}  // namespace platehand::fsm
