#pragma once
// Cartesian pose filter for marker estimates (study section 2.4.2): mean translation,
// quaternion-eigenvector rotation average (Markley et al. 2007), consensus outlier
// rejection (e.g. a flipped planar-marker solution), optional Assumption III projection.
// Non-RT (runs in the vision worker); fixed capacity, no allocation.
#include <array>
#include <cstdint>

#include "geometry/se3.hpp"

namespace platehand::geometry {

struct PoseFilterOptions {
  double inlier_translation_m = 0.005;
  double inlier_rotation_rad = deg_to_rad(5.0);
  int min_inliers = 3;
  // Assumption III: rotate the average minimally so its z axis is parallel to `level_axis`
  // (world z expressed in the estimates' frame).
  bool level_z = false;
  Eigen::Vector3d level_axis = Eigen::Vector3d::UnitZ();
};

enum class PoseFilterStatus : std::uint8_t { kOk, kEmpty, kTooFewInliers, kNonFinite };
const char* to_string(PoseFilterStatus status) noexcept;

struct PoseFilterResult {
  PoseFilterStatus status = PoseFilterStatus::kEmpty;
  Pose mean = Pose::Identity();
  int used = 0;
  int rejected = 0;
  double translation_spread_m = 0.0;  // RMS distance of inliers to the mean
  double rotation_spread_rad = 0.0;
};

class PoseFilter {
 public:
  static constexpr int kCapacity = 64;
  explicit PoseFilter(const PoseFilterOptions& options = {}) noexcept : options_(options) {}
  // Adds an estimate; when full, the oldest is overwritten (a sliding window).
  void add(const Pose& estimate) noexcept;
  void clear() noexcept { count_ = 0; next_ = 0; }
  int size() const noexcept { return count_; }
  PoseFilterResult estimate() const noexcept;

 private:
  PoseFilterOptions options_;
  std::array<Pose, kCapacity> samples_{};
  int count_ = 0;
  int next_ = 0;
};

// Rotation average of unit quaternions (sign-invariant): the eigenvector of sum(q q^T)
// with the largest eigenvalue.
Eigen::Quaterniond average_quaternions(const Eigen::Quaterniond* q, int count) noexcept;
// The rotation nearest to R whose z axis is `axis`.
Eigen::Matrix3d level_rotation(const Eigen::Matrix3d& R, const Eigen::Vector3d& axis) noexcept;

}  // namespace platehand::geometry
