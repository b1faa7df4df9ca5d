#pragma once
// The OpenCV cameras' entry in the device table (tools/bringup): the wrist camera as
// `type: v4l2 | images | stream`. OpenCV-linked, non-RT.
#include "drivers/driver_entry.hpp"

namespace platehand::drivers::opencv_camera {
const DriverEntry& opencv_camera_entry();
}
