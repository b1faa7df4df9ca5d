#pragma once
// OpenCV's hand-eye solvers on our observations, for comparison in `platehand eval handeye`
// only. Non-RT; links OpenCV calib3d.
#include <map>
#include <string>
#include <vector>

#include "geometry/hand_eye.hpp"

namespace platehand::tools {

// T_R1tool_cam from each method, keyed opencv_tsai, opencv_park, opencv_horaud,
// opencv_andreff, opencv_daniilidis (calibrateHandEye) and opencv_shah, opencv_li
// (calibrateRobotWorldHandEye).
std::map<std::string, geometry::Pose> opencv_hand_eye_all(const std::vector<geometry::HandEyeObservation>& obs);

}  // namespace platehand::tools
