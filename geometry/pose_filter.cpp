#include "geometry/pose_filter.hpp"

#include <cmath>

#include <Eigen/Eigenvalues>

namespace platehand::geometry {

const char* to_string(PoseFilterStatus s) noexcept {
  switch (s) {
    case PoseFilterStatus::kOk: return "ok";
    case PoseFilterStatus::kEmpty: return "empty";
    case PoseFilterStatus::kTooFewInliers: return "too_few_inliers";
    case PoseFilterStatus::kNonFinite: return "non_finite";
  }
  return "?";
}

void PoseFilter::add(const Pose& estimate) noexcept {
  samples_[static_cast<std::size_t>(next_)] = estimate;
  next_ = (next_ + 1) % kCapacity;
  if (count_ < kCapacity) ++count_;
}

Eigen::Quaterniond average_quaternions(const Eigen::Quaterniond* q, int count) noexcept {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector4d v = q[i].normalized().coeffs();
    M += v * v.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(M);
  const Eigen::Vector4d best = eig.eigenvectors().col(3);  // eigenvalues ascend
  return Eigen::Quaterniond(best(3), best(0), best(1), best(2)).normalized();
}

Eigen::Matrix3d level_rotation(const Eigen::Matrix3d& R, const Eigen::Vector3d& axis) noexcept {
  const Eigen::Vector3d z = axis.normalized();
  // Keep the x axis' heading, make it perpendicular to z.
  Eigen::Vector3d x = R.col(0) - R.col(0).dot(z) * z;
  if (x.norm() < 1e-9) x = R.col(1).cross(z);
  x.normalize();
  Eigen::Matrix3d out;
  out.col(0) = x;
  out.col(1) = z.cross(x);
  out.col(2) = z;
  return out;
}

PoseFilterResult PoseFilter::estimate() const noexcept {
  PoseFilterResult r;
  if (count_ == 0) return r;
  for (int i = 0; i < count_; ++i)
    if (!samples_[static_cast<std::size_t>(i)].matrix().allFinite()) {
      r.status = PoseFilterStatus::kNonFinite;
      return r;
    }
  // Consensus: the sample agreeing (within both tolerances) with the most others seeds the set.
  int best = 0, best_support = -1;
  for (int i = 0; i < count_; ++i) {
    int support = 0;
    for (int j = 0; j < count_; ++j) {
      const Pose& a = samples_[static_cast<std::size_t>(i)];
      const Pose& b = samples_[static_cast<std::size_t>(j)];
      if (translation_error(a, b) <= options_.inlier_translation_m &&
          rotation_error_rad(a, b) <= options_.inlier_rotation_rad)
        ++support;
    }
    if (support > best_support) {
      best_support = support;
      best = i;
    }
  }
  std::array<Eigen::Quaterniond, kCapacity> q;
  std::array<bool, kCapacity> inlier{};
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  int used = 0;
  const Pose& seed = samples_[static_cast<std::size_t>(best)];
  for (int j = 0; j < count_; ++j) {
    const Pose& s = samples_[static_cast<std::size_t>(j)];
    if (translation_error(seed, s) <= options_.inlier_translation_m &&
        rotation_error_rad(seed, s) <= options_.inlier_rotation_rad) {
      inlier[static_cast<std::size_t>(j)] = true;
      q[static_cast<std::size_t>(used)] = Eigen::Quaterniond(s.linear());
      t += s.translation();
      ++used;
    }
  }
  r.used = used;
  r.rejected = count_ - used;
  if (used < std::min(options_.min_inliers, count_)) {
    r.status = PoseFilterStatus::kTooFewInliers;
    return r;
  }
  Eigen::Matrix3d R = average_quaternions(q.data(), used).toRotationMatrix();
  if (options_.level_z) R = level_rotation(R, options_.level_axis);
  r.mean = make_pose(R, t / used);
  double st = 0.0, sr = 0.0;
  for (int j = 0; j < count_; ++j) {
    if (!inlier[static_cast<std::size_t>(j)]) continue;
    st += std::pow(translation_error(r.mean, samples_[static_cast<std::size_t>(j)]), 2);
    sr += std::pow(rotation_error_rad(r.mean, samples_[static_cast<std::size_t>(j)]), 2);
  }
  r.translation_spread_m = std::sqrt(st / used);
  r.rotation_spread_rad = std::sqrt(sr / used);
  r.status = PoseFilterStatus::kOk;
  return r;
}

}  // namespace platehand::geometry
