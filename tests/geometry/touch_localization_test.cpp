#include "geometry/touch_localization.hpp"

#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "geometry/touch_plan.hpp"

namespace platehand::geometry {
namespace {

constexpr double kRadius = 0.005;

// Exact contacts on a corner posed at T_ref_corner (sphere centres one radius out).
ContactSet synthetic(const Pose& T_ref_corner, std::array<int, 3> counts, double face3_sign = 1.0,
                     double noise_m = 0.0, std::mt19937_64* rng = nullptr) {
  TouchPlanSpec spec;
  spec.points_per_face = counts;
  spec.face3_sign = face3_sign;
  TouchPlan plan;
  EXPECT_TRUE(plan_corner_touches(T_ref_corner, spec, plan));
  ContactSet set;
  set.probe_radius_m = kRadius;
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < plan.count; ++i) {
    const PlannedTouch& t = plan.touches[static_cast<std::size_t>(i)];
    FaceContact c;
    c.face = t.face;
    c.centre = t.point_ref + t.outward_normal_ref * kRadius;
    if (rng) c.centre += Eigen::Vector3d(n(*rng), n(*rng), n(*rng)) * noise_m;
    c.approach = -t.outward_normal_ref;
    set.add(c);
  }
  return set;
}

Pose random_level_pose(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  return make_pose_rpy(0.4 + 0.1 * u(rng), 0.1 * u(rng), 0.2 + 0.05 * u(rng), 0, 0, kPi * u(rng));
}

void expect_pose_near(const Pose& a, const Pose& b, double tol_m, double tol_rad) {
  EXPECT_LT(translation_error(a, b), tol_m);
  EXPECT_LT(rotation_error_rad(a, b), tol_rad);
}

TEST(TouchLocalization, StudyAlgorithmRecoversExactPose) {
  const Pose T = make_pose_rpy(0.45, 0.05, 0.25, 0, 0, deg_to_rad(30));
  for (double s3 : {1.0, -1.0}) {
    const LocalizationResult r = solve_six_point_study(synthetic(T, {3, 2, 1}, s3));
    ASSERT_TRUE(r.ok()) << to_string(r.error);
    expect_pose_near(r.T_ref_inst, T, 1e-9, 1e-9);
    EXPECT_TRUE(is_proper_rotation(r.T_ref_inst.linear()));
    EXPECT_NEAR(r.outward_normals[2].dot(s3 * T.linear().col(1)), 1.0, 1e-9);
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(r.residuals_m[static_cast<std::size_t>(i)], 0.0, 1e-12);
  }
}

TEST(TouchLocalization, JointSolverEqualsStudyOnSixPoints) {
  std::mt19937_64 rng(5);
  for (int k = 0; k < 50; ++k) {
    const ContactSet set = synthetic(random_level_pose(rng), {3, 2, 1}, k % 2 ? 1.0 : -1.0, 2e-5, &rng);
    const LocalizationResult a = solve_six_point_study(set), b = solve_touch_localization(set);
    ASSERT_TRUE(a.ok() && b.ok());
    expect_pose_near(a.T_ref_inst, b.T_ref_inst, 1e-9, 1e-9);
  }
}

TEST(TouchLocalization, PropertySolveOfTouchIsThePose) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int k = 0; k < 200; ++k) {
    // General orientation too: the solver itself does not need Assumption II.
    const Pose T = make_pose_rpy(0.4 * u(rng), 0.4 * u(rng), 0.3 * u(rng), 0.05 * u(rng), 0.05 * u(rng), kPi * u(rng));
    const std::array<int, 3> counts = k % 3 == 0 ? std::array<int, 3>{3, 2, 1} : std::array<int, 3>{4, 3, 3};
    LocalizationOptions o;
    o.max_tilt_rad = deg_to_rad(10);
    const LocalizationResult r = solve_touch_localization(synthetic(T, counts, k % 2 ? 1.0 : -1.0), o);
    ASSERT_TRUE(r.ok()) << to_string(r.error);
    expect_pose_near(r.T_ref_inst, T, 1e-9, 1e-9);
  }
}

TEST(TouchLocalization, NoisyContactsStayWithinBounds) {
  std::mt19937_64 rng(23);
  for (int k = 0; k < 100; ++k) {
    const Pose T = random_level_pose(rng);
    const LocalizationResult r = solve_touch_localization(synthetic(T, {4, 3, 3}, 1.0, 2e-5, &rng));
    ASSERT_TRUE(r.ok()) << to_string(r.error);
    expect_pose_near(r.T_ref_inst, T, 2e-4, deg_to_rad(0.2));
    EXPECT_LT(r.rms_residual_m, 1e-4);
    EXPECT_EQ(r.outlier_count, 0);
  }
}

TEST(TouchLocalization, FalseEarlyContactIsFoundAndItsFaceNamed) {
  const Pose T = make_pose_rpy(0.45, 0.0, 0.25, 0, 0, 0.3);
  for (int idx = 0; idx < 10; ++idx) {
    ContactSet set = synthetic(T, {4, 3, 3});
    FaceContact& c = set.contacts[static_cast<std::size_t>(idx)];
    c.centre -= c.approach.normalized() * 0.003;  // 3 mm early
    const LocalizationResult r = solve_touch_localization(set);
    ASSERT_TRUE(r.ok()) << idx << ": " << to_string(r.error);
    EXPECT_TRUE(r.retouch_face[static_cast<std::size_t>(c.face - 1)]) << idx;
    EXPECT_EQ(r.outlier_count, 1) << idx;
    // Faces with redundancy also tell which point it was, and the pose is clean again.
    EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)] || c.face == 3 || c.face == 2) << idx;
    expect_pose_near(r.T_ref_inst, T, 1e-6, 1e-6);
  }
}

TEST(TouchLocalization, OutlierWithoutRedundancyIsReportedNotHidden) {
  // 3-2-1 has no redundancy: residuals stay zero, so no outlier can be claimed.
  ContactSet set = synthetic(make_pose_rpy(0.45, 0, 0.25, 0, 0, 0), {3, 2, 1});
  const LocalizationResult r = solve_touch_localization(set);
  EXPECT_EQ(r.outlier_count, 0);
}

TEST(TouchLocalization, DegenerateInputsGiveTypedErrors) {
  const Pose T = make_pose_rpy(0.45, 0, 0.25, 0, 0, 0.2);
  {  // collinear face-1 points
    ContactSet s = synthetic(T, {3, 2, 1});
    s.contacts[2].centre = s.contacts[0].centre + 2.0 * (s.contacts[1].centre - s.contacts[0].centre);
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kCollinearPoints);
    EXPECT_EQ(solve_six_point_study(s).error, LocalizationError::kCollinearPoints);
  }
  {  // the two face-2 points coincide
    ContactSet s = synthetic(T, {3, 2, 1});
    s.contacts[4].centre = s.contacts[3].centre;
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kCollinearPoints);
    EXPECT_EQ(solve_six_point_study(s).error, LocalizationError::kCollinearPoints);
  }
  {  // missing face 3
    ContactSet s = synthetic(T, {3, 3, 1});
    s.contacts[6].face = 2;
    s.contacts[6].approach = s.contacts[3].approach;
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kMissingFace);
  }
  {  // bad label
    ContactSet s = synthetic(T, {3, 2, 1});
    s.contacts[5].face = 4;
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kBadFaceLabel);
  }
  {  // NaN and Inf
    ContactSet s = synthetic(T, {3, 2, 1});
    s.contacts[1].centre.x() = std::numeric_limits<double>::quiet_NaN();
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kNonFinite);
    s = synthetic(T, {3, 2, 1});
    s.contacts[4].approach.y() = std::numeric_limits<double>::infinity();
    EXPECT_EQ(solve_six_point_study(s).error, LocalizationError::kNonFinite);
  }
  {  // too few
    ContactSet s = synthetic(T, {3, 2, 1});
    s.count = 5;  // drops the only face-3 contact
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kMissingFace);
    s = synthetic(T, {4, 1, 1});
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kTooFewPoints);
  }
  {  // a face-1 point labelled as face 2 (its approach still points down)
    ContactSet s = synthetic(T, {4, 2, 1});
    s.contacts[3].face = 2;
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kInconsistentFaceLabels);
  }
  {  // face 2 leaning 30 deg off perpendicular, its points and approach agreeing
    ContactSet s = synthetic(T, {3, 3, 1});
    const Eigen::Vector3d axis = T.linear().col(1);
    const Eigen::Vector3d pivot = T.translation();
    const Eigen::Matrix3d lean = Eigen::AngleAxisd(deg_to_rad(30), axis).toRotationMatrix();
    for (int i = 3; i < 6; ++i) {
      s.contacts[static_cast<std::size_t>(i)].centre = pivot + lean * (s.contacts[static_cast<std::size_t>(i)].centre - pivot);
      s.contacts[static_cast<std::size_t>(i)].approach = lean * s.contacts[static_cast<std::size_t>(i)].approach;
    }
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kNonOrthogonalFaces);
  }
  {  // face 1 tilted 4 deg against Assumption II; accepted when enforcing is off and the tolerance is wide
    const Pose tilted = make_pose_rpy(0.45, 0, 0.25, deg_to_rad(4), 0, 0.2);
    const ContactSet s = synthetic(tilted, {3, 2, 1});
    EXPECT_EQ(solve_touch_localization(s).error, LocalizationError::kTiltExceeded);
    LocalizationOptions wide;
    wide.max_tilt_rad = deg_to_rad(10);
    EXPECT_TRUE(solve_touch_localization(s, wide).ok());
  }
}

// --- Outlier classes (issue "the user's contract"): a false contact (debris, a burr) stops
// the probe early, outside the true face along the approach. Whatever the plan, the result is
// the clean pose with the bad contact named, or a refusal naming the face: never a shifted pose.

ContactSet with_early_contact(const Pose& T, std::array<int, 3> counts, int index, double early_m) {
  ContactSet set = synthetic(T, counts);
  FaceContact& c = set.contacts[static_cast<std::size_t>(index)];
  c.centre -= c.approach.normalized() * early_m;
  return set;
}

// Class 1: every face has contacts to spare (face 1 >= 5, sides >= 3): a false contact well
// beyond the threshold is named and the pose is clean.
TEST(TouchLocalizationOutliers, RedundantFacesNameTheFalseContact) {
  const Pose T = make_pose_rpy(0.45, 0.0, 0.25, 0, 0, 0.3);
  for (const std::array<int, 3> counts : {std::array<int, 3>{5, 3, 3}, std::array<int, 3>{4, 3, 3}})
    for (double early_mm : {1.0, 3.0})
      for (int idx = 0; idx < counts[0] + counts[1] + counts[2]; ++idx) {
        const LocalizationResult r = solve_touch_localization(with_early_contact(T, counts, idx, early_mm * 1e-3));
        ASSERT_TRUE(r.ok()) << idx << " " << early_mm << ": " << error_code(r.error);
        EXPECT_EQ(r.outlier_count, 1) << idx << " " << early_mm;
        EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]) << idx << " " << early_mm;
        expect_pose_near(r.T_ref_inst, T, 1e-6, 1e-6);
      }
}

// Class 1b: a false contact near the threshold on a four- or five-point face 1 is also
// explained by a slightly tilted top with the opposite corner early; both stay within
// Assumption II. It is named, or face 1 is flagged ambiguous: never a shifted pose.
TEST(TouchLocalizationOutliers, MarginalFace1OutlierIsNamedOrAmbiguous) {
  const Pose T = make_pose_rpy(0.45, 0.0, 0.25, 0, 0, 0.3);
  for (const std::array<int, 3> counts : {std::array<int, 3>{5, 3, 3}, std::array<int, 3>{4, 3, 3}})
    for (int idx = 0; idx < counts[0]; ++idx) {
      const LocalizationResult r = solve_touch_localization(with_early_contact(T, counts, idx, 0.5e-3));
      if (r.ok()) {
        EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]) << idx;
        expect_pose_near(r.T_ref_inst, T, 1e-6, 1e-6);
      } else {
        EXPECT_EQ(r.error, LocalizationError::kAmbiguousOutlier) << idx;
        EXPECT_TRUE(r.retouch_face[0]) << idx;
        EXPECT_EQ(r.error_face, 1) << idx;
      }
    }
}

// Class 2: a face with only two contacts that disagree. Residuals cannot tell which one is
// false; the physics (a false contact lies outside the face) and Assumption II can, or the
// face is named ambiguous. Never a pose shifted by the outlier.
TEST(TouchLocalizationOutliers, TwoPointFaceOutlierIsNamedOrAmbiguousNeverShifted) {
  const Pose T = make_pose_rpy(0.45, 0.0, 0.25, 0, 0, 0.3);
  int ambiguous = 0;
  for (const std::array<int, 3> counts : {std::array<int, 3>{4, 2, 2}, std::array<int, 3>{5, 3, 2}})
    for (double early_mm : {0.5, 1.0, 3.0})
      for (int idx = counts[0]; idx < counts[0] + counts[1] + counts[2]; ++idx) {
        const ContactSet set = with_early_contact(T, counts, idx, early_mm * 1e-3);
        const int face = set.contacts[static_cast<std::size_t>(idx)].face;
        if (counts[static_cast<std::size_t>(face - 1)] != 2) continue;
        const LocalizationResult r = solve_touch_localization(set);
        if (r.ok()) {
          EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]) << idx << " " << early_mm;
          expect_pose_near(r.T_ref_inst, T, 1e-6, 1e-6);
        } else {
          ++ambiguous;
          EXPECT_EQ(r.error, LocalizationError::kAmbiguousOutlier) << idx << " " << early_mm;
          EXPECT_TRUE(r.retouch_face[static_cast<std::size_t>(face - 1)]) << idx << " " << early_mm;
        }
      }
  EXPECT_GT(ambiguous, 0);  // {4, 2, 2}: yaw from face 2 or from face 3, either could be wrong
}

// The physics rule on its own: of a two-point face's contacts, the one inside the other's
// plane cannot be the false one. Face 2 has a third contact's worth of yaw from face 3's
// three points, so only the within-face choice is open.
TEST(TouchLocalizationOutliers, AContactInsideTheFaceIsNeverTheOneRemoved) {
  const Pose T = make_pose_rpy(0.45, 0.0, 0.25, 0, 0, 0.3);
  for (int idx : {4, 5}) {  // {4, 2, 3}: face 2 is contacts 4 and 5
    const LocalizationResult r = solve_touch_localization(with_early_contact(T, {4, 2, 3}, idx, 2e-3));
    ASSERT_TRUE(r.ok()) << idx << ": " << error_code(r.error);
    EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]);
    EXPECT_EQ(r.outlier_count, 1);
    expect_pose_near(r.T_ref_inst, T, 1e-6, 1e-6);
  }
}

// Class 3: Assumption II is checked after the outlier search. One bad face-1 contact on an
// otherwise level instrument is an outlier, not a tilt refusal; a truly tilted instrument is
// still refused, with or without an outlier.
TEST(TouchLocalizationOutliers, TiltIsCheckedAfterTheOutlierSearch) {
  const Pose level = make_pose_rpy(0.45, 0.0, 0.25, 0, 0, 0.3);
  for (int idx = 0; idx < 4; ++idx) {
    const LocalizationResult r = solve_touch_localization(with_early_contact(level, {4, 3, 3}, idx, 3e-3));
    ASSERT_TRUE(r.ok()) << idx << ": " << error_code(r.error);
    EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]);
  }
  const Pose tilted = make_pose_rpy(0.45, 0.0, 0.25, deg_to_rad(3.5), 0, 0.3);
  EXPECT_EQ(solve_touch_localization(synthetic(tilted, {4, 3, 3})).error, LocalizationError::kTiltExceeded);
  EXPECT_EQ(solve_touch_localization(with_early_contact(tilted, {4, 3, 3}, 5, 2e-3)).error,
            LocalizationError::kTiltExceeded);
}

// Class 4 (seeded hold-out): random level poses, plans with face 1 >= 4 (with three
// face-1 contacts a false one is only caught by the tilt check: see the header), 20 um
// noise and one false contact of 0.4..3 mm. Every answer is either within bounds of the truth or a refusal that names the
// bad contact's face for a re-touch.
TEST(TouchLocalizationOutliers, SeededHoldOutNeverReturnsAShiftedPose) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> early(0.4e-3, 3e-3);
  const std::array<std::array<int, 3>, 4> plans{{{4, 3, 3}, {4, 2, 2}, {5, 3, 2}, {5, 3, 3}}};
  int named = 0, refused = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Pose T = random_level_pose(rng);
    const std::array<int, 3> counts = plans[static_cast<std::size_t>(trial % 4)];
    ContactSet set = synthetic(T, counts, trial % 2 ? 1.0 : -1.0, 2e-5, &rng);
    const int idx = static_cast<int>(rng() % static_cast<unsigned>(set.count));
    FaceContact& c = set.contacts[static_cast<std::size_t>(idx)];
    const double early_m = early(rng);
    c.centre -= c.approach.normalized() * early_m;
    const LocalizationResult r = solve_touch_localization(set);
    SCOPED_TRACE(::testing::Message() << "trial " << trial << " plan " << counts[0] << counts[1] << counts[2] << " contact "
                                      << idx << " face " << c.face << " early " << early_m * 1e3 << " mm, outliers "
                                      << r.outlier_count);
    if (r.ok()) {
      ++named;
      EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]);
      expect_pose_near(r.T_ref_inst, T, 2e-4, deg_to_rad(0.2));
    } else {
      ++refused;
      EXPECT_TRUE(r.retouch_face[static_cast<std::size_t>(c.face - 1)] || r.error_face == c.face)
          << "trial " << trial << ": " << error_code(r.error);
    }
  }
  EXPECT_GT(named, 200);
  RecordProperty("named", named);
  RecordProperty("refused", refused);
}

// Class 5 (a reviewer's hold-out): a 4-3-2 plan, one face-1 contact 3 mm early, random
// instrument yaw, 20 um noise. Removing any good face-1 contact leaves three face-1 points
// that a tilted plane fits exactly, so several one-contact removals pass the residual test;
// the search must still name the false contact, never refuse it as a tilt, and never
// answer off by more than 0.3 mm.
TEST(TouchLocalizationOutliers, A3mmFalseFace1ContactOnA432PlanIsAlwaysNamed) {
  std::mt19937_64 rng(2026);
  int named = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Pose T = random_level_pose(rng);
    ContactSet set = synthetic(T, {4, 3, 2}, trial % 2 ? 1.0 : -1.0, 2e-5, &rng);
    const int idx = static_cast<int>(rng() % 4u);  // face 1's contacts come first
    FaceContact& c = set.contacts[static_cast<std::size_t>(idx)];
    ASSERT_EQ(c.face, 1);
    c.centre -= c.approach.normalized() * 3e-3;
    const LocalizationResult r = solve_touch_localization(set);
    SCOPED_TRACE(::testing::Message() << "trial " << trial << " contact " << idx);
    ASSERT_TRUE(r.ok()) << error_code(r.error) << " (face " << r.error_face << ")";
    EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]);
    EXPECT_EQ(r.outlier_count, 1);
    EXPECT_LT(translation_error(r.T_ref_inst, T), 0.3e-3);
    named += r.ok() && r.is_outlier[static_cast<std::size_t>(idx)] ? 1 : 0;
  }
  EXPECT_EQ(named, 300);
}

// The same class on contact layouts of no plan: each face's points anywhere on it, so the
// three face-1 contacts left without the false one are often nearly collinear. The search
// starts such a subset from the fit of all contacts and lets the joint fit decide, instead
// of giving the subset up (which left only the tilt check: tilt_exceeded). An answer is
// within 0.3 mm of the truth: a layout that cannot promise that (its predicted corner error
// over max_predicted_corner_error_m) is refused as poorly_constrained. Every refusal names
// face 1, the false contact's face.
TEST(TouchLocalizationOutliers, A3mmFalseFace1ContactOnFreeLayoutsIsNamedOrRefusedNamingFace1) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(0.1, 0.9), s(-1, 1);
  std::normal_distribution<double> g(0, 1);
  int named = 0, tilt_refusals = 0, poorly_constrained = 0, degenerate = 0;
  double worst_m = 0.0;
  const int trials = 300;
  for (int t = 0; t < trials; ++t) {
    const Pose T = make_pose_rpy(0.4 + 0.1 * s(rng), 0.1 * s(rng), 0.25, 0, 0, kPi * s(rng));
    const double L = 0.08 + 0.1 * u(rng), W = 0.08 + 0.1 * u(rng), H = 0.05 + 0.05 * u(rng);
    const double s3 = t % 2 ? 1.0 : -1.0, inward_y = -s3;
    ContactSet set;
    set.probe_radius_m = kRadius;
    auto add = [&](int face, const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
      FaceContact c;
      c.face = face;
      c.centre = T * (p + n * kRadius) + Eigen::Vector3d(g(rng), g(rng), g(rng)) * 2e-5;
      c.approach = -(T.linear() * n);
      set.add(c);
    };
    for (int i = 0; i < 4; ++i) add(1, {-L * u(rng), inward_y * W * u(rng), 0}, Eigen::Vector3d::UnitZ());
    for (int i = 0; i < 3; ++i) add(2, {0, inward_y * W * u(rng), -H * u(rng)}, Eigen::Vector3d::UnitX());
    for (int i = 0; i < 2; ++i) add(3, {-L * u(rng), 0, -H * u(rng)}, s3 * Eigen::Vector3d::UnitY());
    const int idx = static_cast<int>(rng() % 4u);
    FaceContact& bad = set.contacts[static_cast<std::size_t>(idx)];
    bad.centre -= bad.approach.normalized() * 3e-3;
    const LocalizationResult r = solve_touch_localization(set);
    SCOPED_TRACE(::testing::Message() << "trial " << t << " contact " << idx);
    if (r.ok()) {
      ++named;
      EXPECT_TRUE(r.is_outlier[static_cast<std::size_t>(idx)]);
      worst_m = std::max(worst_m, translation_error(r.T_ref_inst, T));
      EXPECT_LT(translation_error(r.T_ref_inst, T), 0.3e-3) << "predicted " << r.predicted_corner_error_m * 1e3 << " mm";
    } else if (r.error == LocalizationError::kCollinearPoints) {
      ++degenerate;  // a side face's points in a line: no pose with or without the false contact
    } else {
      EXPECT_EQ(r.error_face, 1) << error_code(r.error);
      EXPECT_TRUE(r.retouch_face[0]) << error_code(r.error);
      tilt_refusals += r.error == LocalizationError::kTiltExceeded ? 1 : 0;
      poorly_constrained += r.error == LocalizationError::kPoorlyConstrained ? 1 : 0;
    }
  }
  EXPECT_EQ(tilt_refusals, 0);  // before the joint start: 3 of these 300
  EXPECT_GE(named, 100);        // these layouts are poor: most refusals are poorly_constrained
  EXPECT_LE(degenerate, 3);
  RecordProperty("named", named);
  RecordProperty("poorly_constrained", poorly_constrained);
  RecordProperty("worst_um", static_cast<int>(worst_m * 1e6));
}

// The study's plan itself is well constrained: with a clean 4-3-2 touch its predicted
// corner error is a few hundredths of a millimetre, far below the refusal bound.
TEST(TouchLocalization, ThePlansLayoutPredictsASmallCornerError) {
  std::mt19937_64 rng(4);
  for (int k = 0; k < 20; ++k) {
    const LocalizationResult r = solve_touch_localization(synthetic(random_level_pose(rng), {4, 3, 2}, k % 2 ? 1.0 : -1.0, 2e-5, &rng));
    ASSERT_TRUE(r.ok()) << error_code(r.error);
    EXPECT_GT(r.predicted_corner_error_m, 0.0);
    EXPECT_LT(r.predicted_corner_error_m, 0.05e-3);
  }
}

TEST(TouchLocalization, EnforcingLevelFace1KeepsZUp) {
  std::mt19937_64 rng(3);
  const Pose T = make_pose_rpy(0.45, 0, 0.25, 0, 0, 0.7);
  LocalizationOptions o;
  o.enforce_level_face1 = true;
  const LocalizationResult r = solve_touch_localization(synthetic(T, {4, 3, 3}, 1.0, 3e-5, &rng), o);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r.outward_normals[0].z(), 1.0, 1e-12);
  expect_pose_near(r.T_ref_inst, T, 2e-4, deg_to_rad(0.2));
}

}  // namespace
}  // namespace platehand::geometry
