#pragma once
// The touch solve's parts, private to geometry/: the joint model of three orthogonal
// faces and its fit (touch_fit.cpp: checks, plane fits, closed-form start, Gauss-Newton),
// and what the fit's quality is (touch_fit_quality.cpp: conditioning, predicted corner
// error, subset fits, geometry checks). Pure and allocation-free, like the solvers in
// touch_localization.cpp that use them.
#include <array>

#include <Eigen/Core>

#include "geometry/touch_localization.hpp"

namespace platehand::geometry::touch_fit {

using Mask = std::array<bool, kMaxContacts>;  // true = point is used
struct FaceStats {
  std::array<int, 3> count{};
  std::array<Eigen::Vector3d, 3> mean_approach{};  // unit
};

// Joint model: rotation (three orthogonal outward normals) + three centre-plane offsets.
struct JointModel {
  std::array<Eigen::Vector3d, 3> n;
  std::array<double, 3> d;
};

// Full solve on a subset: init, refine, frame, residuals.
struct SubsetFit {
  LocalizationResult r;
  JointModel m;
};

LocalizationResult failure(LocalizationError e, int face = 0) noexcept;
FaceStats face_stats(const ContactSet& s, const Mask& used) noexcept;
bool split_is_sufficient(const std::array<int, 3>& count) noexcept;
LocalizationResult validate(const ContactSet& s, const Mask& used) noexcept;
Eigen::Vector3d outward(const Eigen::Vector3d& n, const Eigen::Vector3d& approach) noexcept;
void finish_frame(const ContactSet& s, const Mask& used, const std::array<Eigen::Vector3d, 3>& n,
                  const std::array<double, 3>& centre_offsets, LocalizationResult& r) noexcept;
bool fit_plane(const ContactSet& s, const Mask& used, int face, double collinear_ratio, Eigen::Vector3d& normal,
               Eigen::Vector3d& centroid, int& count) noexcept;
LocalizationResult initialise(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                              JointModel& m) noexcept;
Eigen::Vector3d centroid_of(const ContactSet& s, const Mask& used) noexcept;
int refine(const ContactSet& s, const Mask& used, const LocalizationOptions& o, JointModel& m) noexcept;
Eigen::Matrix<double, 6, 1> contact_jacobian(const ContactSet& s, const LocalizationOptions& o, const JointModel& m,
                                             const Eigen::Vector3d& c, int i) noexcept;
Eigen::Matrix<double, 6, 6> joint_hessian(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                                          const JointModel& m, const Eigen::Vector3d& c) noexcept;
bool well_conditioned(const ContactSet& s, const Mask& used, const LocalizationOptions& o, const JointModel& m) noexcept;
double predicted_corner_error(const ContactSet& s, const Mask& used, const LocalizationOptions& o, const JointModel& m,
                              const Eigen::Vector3d& corner, int* weakest_face) noexcept;
SubsetFit solve_subset_model(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                             const JointModel* start = nullptr) noexcept;
double prediction_factor(const ContactSet& s, const Mask& used, const LocalizationOptions& o, const JointModel& m,
                         int index) noexcept;
double max_abs_residual(const ContactSet& s, const Mask& used, const LocalizationResult& r, int* worst) noexcept;
LocalizationResult check_geometry(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                                  LocalizationResult r, bool include_tilt) noexcept;
double pose_disagreement_m(const Pose& a, const Pose& b) noexcept;
LocalizationResult refuse_if_poorly_constrained(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                                                LocalizationResult r) noexcept;

}  // namespace platehand::geometry::touch_fit
