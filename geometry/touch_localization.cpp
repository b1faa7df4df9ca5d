#include "geometry/touch_localization.hpp"

#include "geometry/touch_fit.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace platehand::geometry {

const char* to_string(LocalizationError e) noexcept {
  switch (e) {
    case LocalizationError::kNone: return "no error";
    case LocalizationError::kNonFinite: return "a point, approach direction or the probe radius is not finite";
    case LocalizationError::kBadFaceLabel: return "face labels must be 1, 2 or 3";
    case LocalizationError::kMissingFace: return "a face has no contact";
    case LocalizationError::kTooFewPoints: return "too few contacts: need at least a 3-2-1 split over the three faces";
    case LocalizationError::kCollinearPoints: return "the points on a face are collinear or coincide";
    case LocalizationError::kNonOrthogonalFaces: return "the faces are not mutually perpendicular within tolerance";
    case LocalizationError::kInconsistentFaceLabels: return "approach directions contradict the face labels";
    case LocalizationError::kTiltExceeded: return "face 1 is not parallel to the reference xy plane (Assumption II)";
    case LocalizationError::kOutliersUnresolvable: return "outliers found, and too few contacts remain without them";
    case LocalizationError::kAmbiguousOutlier:
      return "the contacts disagree and more than one of them could be the false one: touch the named faces again";
    case LocalizationError::kNoConvergence: return "the least-squares fit did not converge";
    case LocalizationError::kPoorlyConstrained:
      return "the contacts' layout leaves the corner too uncertain: touch the named face again, further apart";
  }
  return "?";
}

const char* error_code(LocalizationError e) noexcept {
  switch (e) {
    case LocalizationError::kNone: return "none";
    case LocalizationError::kNonFinite: return "non_finite";
    case LocalizationError::kBadFaceLabel: return "bad_face_label";
    case LocalizationError::kMissingFace: return "missing_face";
    case LocalizationError::kTooFewPoints: return "too_few_points";
    case LocalizationError::kCollinearPoints: return "collinear_points";
    case LocalizationError::kNonOrthogonalFaces: return "non_orthogonal_faces";
    case LocalizationError::kInconsistentFaceLabels: return "inconsistent_face_labels";
    case LocalizationError::kTiltExceeded: return "tilt_exceeded";
    case LocalizationError::kOutliersUnresolvable: return "outliers_unresolvable";
    case LocalizationError::kAmbiguousOutlier: return "ambiguous_outlier";
    case LocalizationError::kNoConvergence: return "no_convergence";
    case LocalizationError::kPoorlyConstrained: return "poorly_constrained";
  }
  return "?";
}

using namespace touch_fit;  // the joint model and its checks (touch_fit.hpp)


LocalizationResult solve_six_point_study(const ContactSet& s, const LocalizationOptions& o) noexcept {
  Mask all{};
  for (int i = 0; i < s.count && i < kMaxContacts; ++i) all[static_cast<std::size_t>(i)] = true;
  LocalizationResult v = validate(s, all);
  if (!v.ok()) return v;
  // First 3 / 2 / 1 contacts of faces 1 / 2 / 3.
  std::array<Eigen::Vector3d, 6> p;
  std::array<int, 3> taken{};
  Mask used{};
  const std::array<int, 3> need{3, 2, 1};
  const std::array<int, 3> base{0, 3, 5};
  for (int i = 0; i < s.count; ++i) {
    const auto k = static_cast<std::size_t>(s.contacts[static_cast<std::size_t>(i)].face - 1);
    if (taken[k] < need[k]) {
      p[static_cast<std::size_t>(base[k] + taken[k]++)] = s.contacts[static_cast<std::size_t>(i)].centre;
      used[static_cast<std::size_t>(i)] = true;
    }
  }
  if (taken != need) return failure(LocalizationError::kTooFewPoints);
  const FaceStats st = face_stats(s, all);
  // Equation 3: n1 = l12 x l23.
  const Eigen::Vector3d l12 = p[1] - p[0], l23 = p[2] - p[1];
  Eigen::Vector3d n1 = l12.cross(l23);
  if (n1.norm() < o.collinear_ratio * l12.norm() * l23.norm() || n1.norm() < 1e-12)
    return failure(LocalizationError::kCollinearPoints, 1);
  n1 = outward(n1.normalized(), st.mean_approach[0]);
  if (o.enforce_level_face1) n1 = Eigen::Vector3d(0, 0, n1.z() >= 0 ? 1.0 : -1.0);
  const double d1 = n1.dot(p[0]);  // equation 4
  // Equation 5: project p_1,2 onto plane 1 along n1, giving the third point of plane 2.
  const Eigen::Vector3d p32 = p[3] + (d1 - n1.dot(p[3])) * n1;
  Eigen::Vector3d n2 = (p[4] - p[3]).cross(p32 - p[3]);
  if ((p[4] - p[3]).norm() < o.min_point_spread_m || n2.norm() < 1e-15) {
    // p_1,2 on plane 1 makes the study's third point coincide with it; plane 2 still contains n1.
    n2 = (p[4] - p[3]).cross(n1);
    if ((p[4] - p[3] - n1.dot(p[4] - p[3]) * n1).norm() < o.min_point_spread_m)
      return failure(LocalizationError::kCollinearPoints, 2);
  }
  n2 = outward(n2.normalized(), st.mean_approach[1]);
  const double d2 = n2.dot(p[3]);
  // Plane 3: p_1,3 with its projections onto planes 1 and 2.
  const Eigen::Vector3d p23 = p[5] + (d1 - n1.dot(p[5])) * n1;
  const Eigen::Vector3d p33 = p[5] + (d2 - n2.dot(p[5])) * n2;
  Eigen::Vector3d n3 = (p23 - p[5]).cross(p33 - p[5]);
  if (n3.norm() < 1e-15) n3 = n1.cross(n2);  // p_1,3 on the plane-1/plane-2 edge
  n3 = outward(n3.normalized(), st.mean_approach[2]);
  // Equations 6-7: T = (n1 n2 n3), SVD, U V^T; built right-handed as (n2, ±n3, n1).
  const double handedness = n2.cross(n3).dot(n1) >= 0.0 ? 1.0 : -1.0;
  Eigen::Matrix3d T;
  T.col(0) = n2;
  T.col(1) = handedness * n3;
  T.col(2) = n1;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(T, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (!is_proper_rotation(R, 1e-9)) return failure(LocalizationError::kNonOrthogonalFaces);
  std::array<Eigen::Vector3d, 3> n{R.col(2), R.col(0), handedness * R.col(1)};
  // Centre-plane offsets through the points that defined each plane.
  std::array<double, 3> d{};
  d[0] = (n[0].dot(p[0]) + n[0].dot(p[1]) + n[0].dot(p[2])) / 3.0;
  d[1] = (n[1].dot(p[3]) + n[1].dot(p[4])) / 2.0;
  d[2] = n[2].dot(p[5]);
  LocalizationResult r;
  finish_frame(s, used, n, d, r);
  return check_geometry(s, used, o, r, true);
}

LocalizationResult solve_touch_localization(const ContactSet& s, const LocalizationOptions& o) noexcept {
  Mask used{};
  for (int i = 0; i < s.count && i < kMaxContacts; ++i) used[static_cast<std::size_t>(i)] = true;
  LocalizationResult v = validate(s, used);
  if (!v.ok()) return v;
  const SubsetFit full = solve_subset_model(s, used, o);
  const LocalizationResult& r = full.r;
  if (!r.ok()) return r;
  if (!o.detect_outliers) return refuse_if_poorly_constrained(s, used, o, check_geometry(s, used, o, r, true));

  // A residual beyond the threshold, or beyond 5 sigma of the contact noise, marks an outlier.
  // The noise is the touch repeatability given in the options, never estimated from the
  // contacts themselves: with a few spare contacts, outliers inflate such an estimate until
  // they hide themselves.
  const double noise_m = std::max(o.contact_noise_m, 0.0);
  const double limit = std::max(o.outlier_threshold_m, 5.0 * noise_m);
  // The limit for contact i left out of fit `f` of the contacts `m`: its residual there is
  // the outlier plus the fit's prediction noise at i.
  auto point_limit = [&](const Mask& m, const SubsetFit& f, int i) {
    return std::max(limit, 5.0 * noise_m * std::sqrt(1.0 + prediction_factor(s, m, o, f.m, i)));
  };
  // Does any point of `m` stand out from the fit made without it (its deletion residual)?
  // The full fit spreads one bad contact over all of them, so its own residuals can all
  // stay under the threshold while the pose is shifted.
  auto has_suspect = [&](const Mask& m, const SubsetFit& fit_of_m) {
    const LocalizationResult& fit_all = fit_of_m.r;
    for (int i = 0; i < s.count; ++i) {
      if (!m[static_cast<std::size_t>(i)]) continue;
      Mask without = m;
      without[static_cast<std::size_t>(i)] = false;
      if (!split_is_sufficient(face_stats(s, without).count)) {
        if (std::abs(fit_all.residuals_m[static_cast<std::size_t>(i)]) > limit) return true;
        continue;
      }
      const SubsetFit fit = solve_subset_model(s, without, o, &fit_of_m.m);
      if (fit.r.ok() && std::abs(fit.r.residuals_m[static_cast<std::size_t>(i)]) > point_limit(without, fit, i)) return true;
    }
    return false;
  };
  const bool shape_ok = check_geometry(s, used, o, r, false).ok();
  if (shape_ok && max_abs_residual(s, used, r, nullptr) <= limit && !has_suspect(used, full))
    return refuse_if_poorly_constrained(s, used, o, check_geometry(s, used, o, r, true));  // the tilt check comes last

  // The smallest set of removed contacts that leaves a consistent fit. Physics prunes the
  // candidates: a false contact (debris, a burr) stops the probe early, so a removed contact
  // must lie outside its face's fitted plane, never inside the solid. If candidates that
  // survive disagree on the pose, the evidence is ambiguous and no pose is returned.
  struct Candidate {
    Mask used;
    LocalizationResult fit;
    std::array<bool, 3> faces;
  };
  std::array<Candidate, 16> candidates{};
  int candidate_count = 0;
  bool overflow = false;
  for (int k = 1; k <= std::min(o.max_outliers, 8) && candidate_count == 0 && !overflow; ++k) {
    std::array<int, 8> idx{};
    for (int j = 0; j < k; ++j) idx[static_cast<std::size_t>(j)] = j;
    if (k > s.count) break;
    for (;;) {
      Mask trial = used;
      for (int j = 0; j < k; ++j) trial[static_cast<std::size_t>(idx[static_cast<std::size_t>(j)])] = false;
      if (split_is_sufficient(face_stats(s, trial).count)) {
        const SubsetFit subset = solve_subset_model(s, trial, o, &full.m);
        const LocalizationResult& fit = subset.r;
        if (fit.ok() && check_geometry(s, trial, o, fit, true).ok()) {
          bool removed_outside = true;
          std::array<bool, 3> faces{};
          for (int j = 0; j < k; ++j) {
            const int i = idx[static_cast<std::size_t>(j)];
            removed_outside = removed_outside && fit.residuals_m[static_cast<std::size_t>(i)] > point_limit(trial, subset, i);
            faces[static_cast<std::size_t>(s.contacts[static_cast<std::size_t>(i)].face - 1)] = true;
          }
          if (removed_outside && max_abs_residual(s, trial, fit, nullptr) <= limit && !has_suspect(trial, subset)) {
            if (candidate_count < static_cast<int>(candidates.size()))
              candidates[static_cast<std::size_t>(candidate_count++)] = Candidate{trial, fit, faces};
            else
              overflow = true;
          }
        }
      }
      int j = k - 1;  // next k-combination of 0..count-1
      while (j >= 0 && idx[static_cast<std::size_t>(j)] == s.count - k + j) --j;
      if (j < 0) break;
      ++idx[static_cast<std::size_t>(j)];
      for (int m = j + 1; m < k; ++m) idx[static_cast<std::size_t>(m)] = idx[static_cast<std::size_t>(m - 1)] + 1;
    }
  }
  if (candidate_count == 0) {
    // No outlier set explains it: a failed geometric check (non-perpendicular faces,
    // tilt) is the more specific diagnosis.
    const LocalizationResult g = check_geometry(s, used, o, r, true);
    if (!g.ok()) return g;
    int worst_point = 0;
    max_abs_residual(s, used, r, &worst_point);
    const int face = s.contacts[static_cast<std::size_t>(worst_point)].face;
    LocalizationResult f = failure(LocalizationError::kOutliersUnresolvable, face);
    f.retouch_face[static_cast<std::size_t>(face - 1)] = true;
    f.residuals_m = r.residuals_m;
    return f;
  }
  int best = 0;
  for (int c = 1; c < candidate_count; ++c)
    if (candidates[static_cast<std::size_t>(c)].fit.rms_residual_m < candidates[static_cast<std::size_t>(best)].fit.rms_residual_m)
      best = c;
  const Candidate& chosen = candidates[static_cast<std::size_t>(best)];
  std::array<bool, 3> ambiguous_faces{};
  bool ambiguous = overflow;
  for (int c = 0; c < candidate_count; ++c) {
    const Candidate& other = candidates[static_cast<std::size_t>(c)];
    if (pose_disagreement_m(other.fit.T_ref_inst, chosen.fit.T_ref_inst) <= o.ambiguity_tolerance_m) continue;
    ambiguous = true;
    for (int k = 0; k < 3; ++k)
      ambiguous_faces[static_cast<std::size_t>(k)] = ambiguous_faces[static_cast<std::size_t>(k)] ||
                                                      other.faces[static_cast<std::size_t>(k)] ||
                                                      chosen.faces[static_cast<std::size_t>(k)];
  }
  if (ambiguous) {
    if (overflow) ambiguous_faces = {true, true, true};
    int first_face = 1;
    while (first_face < 3 && !ambiguous_faces[static_cast<std::size_t>(first_face - 1)]) ++first_face;
    LocalizationResult f = failure(LocalizationError::kAmbiguousOutlier, first_face);
    f.retouch_face = ambiguous_faces;
    f.residuals_m = r.residuals_m;
    return f;
  }
  LocalizationResult out = check_geometry(s, chosen.used, o, chosen.fit, true);
  for (int i = 0; i < s.count; ++i)
    if (!chosen.used[static_cast<std::size_t>(i)]) {
      out.is_outlier[static_cast<std::size_t>(i)] = true;
      out.retouch_face[static_cast<std::size_t>(s.contacts[static_cast<std::size_t>(i)].face - 1)] = true;
      ++out.outlier_count;
    }
  return refuse_if_poorly_constrained(s, chosen.used, o, out);
}

}  // namespace platehand::geometry
