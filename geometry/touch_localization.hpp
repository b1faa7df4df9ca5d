#pragma once
// Instrument pose from probe contacts on three mutually perpendicular faces
// (study section 2.4.3, equations 3-7), and a generalised joint least-squares solver
// with outlier detection. Pure math, allocation-free (fixed capacity), no I/O.
//
// Input points are probe-sphere centres at contact, in a reference frame `ref`
// (R1_0 on the robot). Face 1 is the face parallel to ref's xy plane (Assumption II).
// Output frame `inst`: origin at the corner where the three true faces meet (the sphere
// radius is removed), z = outward normal of face 1, x = outward normal of face 2,
// y = z × x (parallel to face 3's normal, either sign).
#include <array>
#include <cstdint>

#include "geometry/se3.hpp"

namespace platehand::geometry {

inline constexpr int kMaxContacts = 32;

struct FaceContact {
  int face = 0;                                          // 1, 2 or 3
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();      // sphere centre at contact (m)
  Eigen::Vector3d approach = Eigen::Vector3d::Zero();    // direction the probe moved
};

struct ContactSet {
  std::array<FaceContact, kMaxContacts> contacts{};
  int count = 0;
  double probe_radius_m = 0.005;
  bool add(const FaceContact& c) noexcept {
    if (count >= kMaxContacts) return false;
    contacts[static_cast<std::size_t>(count++)] = c;
    return true;
  }
};

enum class LocalizationError : std::uint8_t {
  kNone,
  kNonFinite,               // NaN/Inf in a point, an approach or the radius
  kBadFaceLabel,            // a label other than 1, 2, 3
  kMissingFace,             // a face with no contact
  kTooFewPoints,            // fewer than a 3-2-1 split, or more than kMaxContacts
  kCollinearPoints,         // the 3-point face is (near) collinear, or a 2-point face's points coincide
  kNonOrthogonalFaces,      // the faces are far from mutually perpendicular
  kInconsistentFaceLabels,  // approach directions contradict the labels
  kTiltExceeded,            // face 1 not parallel to ref xy within tolerance (Assumption II)
  kOutliersUnresolvable,    // outliers found, but removing them leaves too few points
  kAmbiguousOutlier,        // more than one contact could be the false one, with different poses
  kNoConvergence,
  kPoorlyConstrained,       // the contacts' layout leaves the corner less certain than options allow
};
const char* to_string(LocalizationError error) noexcept;
const char* error_code(LocalizationError error) noexcept;  // snake_case, for JSON

struct LocalizationOptions {
  double outlier_threshold_m = 0.30e-3;     // |residual| beyond this marks an outlier
  double max_face_angle_error_rad = deg_to_rad(10.0);  // perpendicularity tolerance
  double collinear_ratio = 0.05;            // 2nd/1st singular value of a face's points
  double min_point_spread_m = 2e-3;         // 2-point faces: points closer than this coincide
  double max_tilt_rad = deg_to_rad(2.0);    // Assumption II check
  bool enforce_level_face1 = false;         // constrain face 1 to exactly ref xy
  bool detect_outliers = true;
  int max_outliers = 2;                      // largest outlier set searched for (1..8)
  double contact_noise_m = 0.02e-3;          // touch repeatability (1 sigma), scales leave-one-out limits
  double ambiguity_tolerance_m = 0.1e-3;     // candidate poses closer than this agree (50 mm cube)
  // The corner's predicted error (RMS over x, y, z, from the used contacts' layout and
  // contact_noise_m) above which no pose is returned: 0.1 mm keeps 3 sigma within 0.3 mm.
  double max_predicted_corner_error_m = 0.1e-3;
  int max_iterations = 20;
};

struct LocalizationResult {
  LocalizationError error = LocalizationError::kNone;
  int error_face = 0;                         // the face an error refers to, if any
  Pose T_ref_inst = Pose::Identity();
  std::array<Eigen::Vector3d, 3> outward_normals{};  // by face label 1..3 at [0..2]
  std::array<double, 3> face_offsets_m{};     // true face plane: n · x = offset
  std::array<double, kMaxContacts> residuals_m{};  // signed distance of each centre to its sphere-centre plane
  std::array<bool, kMaxContacts> is_outlier{};
  int outlier_count = 0;
  std::array<bool, 3> retouch_face{};         // faces that should be touched again
  double rms_residual_m = 0.0;
  // The corner's predicted position error (RMS over x, y, z) from the used contacts' layout
  // and LocalizationOptions::contact_noise_m: what the geometry of the touches allows.
  double predicted_corner_error_m = 0.0;
  double tilt_rad = 0.0;                      // face 1 normal vs ref z
  int iterations = 0;
  bool ok() const noexcept { return error == LocalizationError::kNone; }
};

// The study's construction, exactly 3-2-1 (uses the first 3 / 2 / 1 contacts of faces
// 1 / 2 / 3): plane 1 from three points, plane 2 from two points and the projection of
// one onto plane 1, plane 3 likewise, then SVD orthogonalisation and plane intersection.
LocalizationResult solve_six_point_study(const ContactSet& contacts,
                                         const LocalizationOptions& options = {}) noexcept;

// Joint least squares over N >= 6 contacts in any 3-2-1-or-more split: three mutually
// orthogonal planes (rotation + three offsets) fitted to all points, per-point residuals.
// Outliers: a contact whose leave-one-out residual exceeds max(threshold, 5 sigma of the
// contact noise scaled by the fit's prediction noise there) is suspect; the smallest set of
// removed contacts that leaves a consistent fit is searched for, and only sets whose removed
// contacts lie outside their face are kept (a false contact stops the probe early, never
// inside the solid). Several such sets with different poses give kAmbiguousOutlier naming
// their faces; none gives kOutliersUnresolvable or the failed geometric check. Assumption II
// (the tilt) is checked on the result of that search, not before it. A subset whose
// closed-form start fails on a (near) collinear face, such as the three face-1 contacts a
// 4-point face leaves without its false one, starts from the fit of all contacts instead
// and is kept when the joint model still fixes all six parameters there. An answer whose
// predicted corner error is over max_predicted_corner_error_m is kPoorlyConstrained.
// Limits of redundancy, by construction: a face-1 outlier needs >= 4 face-1 contacts (with
// three, only the tilt check can catch it); a side face with two contacts can only be
// attributed with the help of the other side face; k false contacts need more than k spare
// contacts (two early side contacts that one yaw explains look like a consistent set).
LocalizationResult solve_touch_localization(const ContactSet& contacts,
                                            const LocalizationOptions& options = {}) noexcept;

}  // namespace platehand::geometry
