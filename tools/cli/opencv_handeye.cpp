#include "tools/cli/opencv_handeye.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace platehand::tools {

namespace {
void split(const geometry::Pose& T, cv::Mat& R, cv::Mat& t) {
  const Eigen::Matrix3d Re = T.linear();
  const Eigen::Vector3d te = T.translation();
  cv::eigen2cv(Re, R);
  cv::eigen2cv(te, t);
}
geometry::Pose join(const cv::Mat& R, const cv::Mat& t) {
  Eigen::Matrix3d Re;
  Eigen::Vector3d te;
  cv::cv2eigen(R, Re);
  cv::cv2eigen(t, te);
  return geometry::make_pose(Re, te);
}
}  // namespace

std::map<std::string, geometry::Pose> opencv_hand_eye_all(const std::vector<geometry::HandEyeObservation>& obs) {
  std::map<std::string, geometry::Pose> out;
  std::vector<cv::Mat> R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, R_base2gripper, t_base2gripper;
  for (const auto& o : obs) {
    cv::Mat R, t;
    split(o.T_R1_0_R1tool, R, t);  // gripper2base = T_base_gripper
    R_gripper2base.push_back(R.clone());
    t_gripper2base.push_back(t.clone());
    split(o.T_R1_0_R1tool.inverse(), R, t);  // base2gripper = T_gripper_base
    R_base2gripper.push_back(R.clone());
    t_base2gripper.push_back(t.clone());
    split(o.T_cam_marker, R, t);  // target2cam = world2cam = T_cam_marker
    R_target2cam.push_back(R.clone());
    t_target2cam.push_back(t.clone());
  }
  const std::pair<const char*, cv::HandEyeCalibrationMethod> hand_eye[] = {
      {"opencv_tsai", cv::CALIB_HAND_EYE_TSAI},       {"opencv_park", cv::CALIB_HAND_EYE_PARK},
      {"opencv_horaud", cv::CALIB_HAND_EYE_HORAUD},   {"opencv_andreff", cv::CALIB_HAND_EYE_ANDREFF},
      {"opencv_daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS},
  };
  for (const auto& [name, method] : hand_eye) {
    cv::Mat R, t;
    cv::calibrateHandEye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, R, t, method);
    out[name] = join(R, t);  // cam2gripper = T_gripper_cam
  }
  const std::pair<const char*, cv::RobotWorldHandEyeCalibrationMethod> robot_world[] = {
      {"opencv_shah", cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH}, {"opencv_li", cv::CALIB_ROBOT_WORLD_HAND_EYE_LI}};
  for (const auto& [name, method] : robot_world) {
    cv::Mat R_b2w, t_b2w, R_g2c, t_g2c;
    cv::calibrateRobotWorldHandEye(R_target2cam, t_target2cam, R_base2gripper, t_base2gripper, R_b2w, t_b2w, R_g2c,
                                   t_g2c, method);
    out[name] = join(R_g2c, t_g2c).inverse();  // gripper2cam = T_cam_gripper
  }
  return out;
}

}  // namespace platehand::tools
