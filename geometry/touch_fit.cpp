#include "geometry/touch_fit.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace platehand::geometry::touch_fit {

LocalizationResult failure(LocalizationError e, int face) noexcept {
  LocalizationResult r;
  r.error = e;
  r.error_face = face;
  return r;
}

FaceStats face_stats(const ContactSet& s, const Mask& used) noexcept {
  FaceStats st;
  for (auto& a : st.mean_approach) a.setZero();
  for (int i = 0; i < s.count; ++i) {
    if (!used[static_cast<std::size_t>(i)]) continue;
    const FaceContact& c = s.contacts[static_cast<std::size_t>(i)];
    const auto k = static_cast<std::size_t>(c.face - 1);
    ++st.count[k];
    st.mean_approach[k] += c.approach.normalized();
  }
  for (auto& a : st.mean_approach)
    if (a.norm() > 0) a.normalize();
  return st;
}

bool split_is_sufficient(const std::array<int, 3>& count) noexcept {
  std::array<int, 3> c = count;
  std::sort(c.begin(), c.end(), std::greater<int>());
  return c[0] >= 3 && c[1] >= 2 && c[2] >= 1;
}

// Input checks shared by both solvers.
LocalizationResult validate(const ContactSet& s, const Mask& used) noexcept {
  if (!std::isfinite(s.probe_radius_m) || s.probe_radius_m < 0.0) return failure(LocalizationError::kNonFinite);
  if (s.count < 1 || s.count > kMaxContacts) return failure(LocalizationError::kTooFewPoints);
  for (int i = 0; i < s.count; ++i) {
    const FaceContact& c = s.contacts[static_cast<std::size_t>(i)];
    if (c.face < 1 || c.face > 3) return failure(LocalizationError::kBadFaceLabel);
    if (!c.centre.allFinite() || !c.approach.allFinite()) return failure(LocalizationError::kNonFinite, c.face);
    if (c.approach.norm() < 1e-9) return failure(LocalizationError::kNonFinite, c.face);
  }
  const FaceStats st = face_stats(s, used);
  for (int k = 0; k < 3; ++k)
    if (st.count[static_cast<std::size_t>(k)] == 0) return failure(LocalizationError::kMissingFace, k + 1);
  if (s.count < 6 || !split_is_sufficient(st.count)) return failure(LocalizationError::kTooFewPoints);
  // Within a face the probe moved the same way; across faces roughly perpendicular ways.
  const double same_face_cos = std::cos(deg_to_rad(45.0));
  for (int i = 0; i < s.count; ++i) {
    const FaceContact& c = s.contacts[static_cast<std::size_t>(i)];
    if (c.approach.normalized().dot(st.mean_approach[static_cast<std::size_t>(c.face - 1)]) < same_face_cos)
      return failure(LocalizationError::kInconsistentFaceLabels, c.face);
  }
  for (int a = 0; a < 3; ++a)
    for (int b = a + 1; b < 3; ++b)
      if (std::abs(st.mean_approach[static_cast<std::size_t>(a)].dot(st.mean_approach[static_cast<std::size_t>(b)])) >
          same_face_cos)
        return failure(LocalizationError::kInconsistentFaceLabels, b + 1);
  return LocalizationResult{};
}

Eigen::Vector3d outward(const Eigen::Vector3d& n, const Eigen::Vector3d& approach) noexcept {
  return n.dot(approach) > 0.0 ? Eigen::Vector3d(-n) : n;
}

// Frame from orthogonal outward normals by label: x = n2, z = n1, y = z × x.
void finish_frame(const ContactSet& s, const Mask& used, const std::array<Eigen::Vector3d, 3>& n,
                  const std::array<double, 3>& centre_offsets, LocalizationResult& r) noexcept {
  r.outward_normals = n;
  Eigen::Matrix3d N;
  Eigen::Vector3d d;
  for (int k = 0; k < 3; ++k) {
    r.face_offsets_m[static_cast<std::size_t>(k)] = centre_offsets[static_cast<std::size_t>(k)] - s.probe_radius_m;
    N.row(k) = n[static_cast<std::size_t>(k)].transpose();
    d(k) = r.face_offsets_m[static_cast<std::size_t>(k)];
  }
  Eigen::Matrix3d R;
  R.col(0) = n[1];
  R.col(2) = n[0];
  R.col(1) = n[0].cross(n[1]);
  r.T_ref_inst = make_pose(R, N.partialPivLu().solve(d));
  double sum_sq = 0.0;
  int used_count = 0;
  for (int i = 0; i < s.count; ++i) {
    const FaceContact& c = s.contacts[static_cast<std::size_t>(i)];
    const auto k = static_cast<std::size_t>(c.face - 1);
    const double res = n[k].dot(c.centre) - centre_offsets[k];
    r.residuals_m[static_cast<std::size_t>(i)] = res;
    if (used[static_cast<std::size_t>(i)]) {
      sum_sq += res * res;
      ++used_count;
    }
  }
  r.rms_residual_m = used_count ? std::sqrt(sum_sq / used_count) : 0.0;
  r.tilt_rad = std::acos(std::clamp(std::abs(n[0].z()), 0.0, 1.0));
}

// Least-squares plane through a face's used points: returns false if collinear.
bool fit_plane(const ContactSet& s, const Mask& used, int face, double collinear_ratio, Eigen::Vector3d& normal,
               Eigen::Vector3d& centroid, int& count) noexcept {
  centroid.setZero();
  count = 0;
  for (int i = 0; i < s.count; ++i)
    if (used[static_cast<std::size_t>(i)] && s.contacts[static_cast<std::size_t>(i)].face == face) {
      centroid += s.contacts[static_cast<std::size_t>(i)].centre;
      ++count;
    }
  if (count < 3) return false;
  centroid /= count;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i = 0; i < s.count; ++i)
    if (used[static_cast<std::size_t>(i)] && s.contacts[static_cast<std::size_t>(i)].face == face) {
      const Eigen::Vector3d q = s.contacts[static_cast<std::size_t>(i)].centre - centroid;
      scatter += q * q.transpose();
    }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(scatter, Eigen::ComputeFullU);
  const Eigen::Vector3d sv = svd.singularValues().cwiseSqrt();
  if (sv(0) <= 0.0 || sv(1) < collinear_ratio * sv(0) || sv(1) < 1e-4) return false;
  normal = svd.matrixU().col(2);
  return true;
}


// Closed-form start: primary plane fit, secondary direction, tertiary by cross product.
LocalizationResult initialise(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                              JointModel& m) noexcept {
  const FaceStats st = face_stats(s, used);
  // Primary: a face with >= 3 non-collinear points, face 1 first.
  int primary = 0;
  Eigen::Vector3d n_p, c_p;
  int count = 0;
  int collinear_face = 0;
  for (int k : {1, 2, 3}) {
    if (st.count[static_cast<std::size_t>(k - 1)] < 3) continue;
    if (fit_plane(s, used, k, o.collinear_ratio, n_p, c_p, count)) {
      primary = k;
      break;
    }
    if (collinear_face == 0) collinear_face = k;
  }
  if (primary == 0) return failure(LocalizationError::kCollinearPoints, collinear_face);
  n_p = outward(n_p, st.mean_approach[static_cast<std::size_t>(primary - 1)]);
  if (o.enforce_level_face1 && primary == 1) n_p = Eigen::Vector3d(0, 0, n_p.z() >= 0 ? 1.0 : -1.0);

  // Secondary: of the other faces with >= 2 points, the one whose points spread most
  // within the primary plane; its principal direction there fixes the rotation about n_p.
  const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - n_p * n_p.transpose();
  int secondary = 0;
  double best_spread = -1.0;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  for (int k = 1; k <= 3; ++k) {
    if (k == primary || st.count[static_cast<std::size_t>(k - 1)] < 2) continue;
    Eigen::Vector3d c_s = Eigen::Vector3d::Zero();
    int n_s = 0;
    for (int i = 0; i < s.count; ++i)
      if (used[static_cast<std::size_t>(i)] && s.contacts[static_cast<std::size_t>(i)].face == k) {
        c_s += s.contacts[static_cast<std::size_t>(i)].centre;
        ++n_s;
      }
    c_s /= n_s;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int i = 0; i < s.count; ++i)
      if (used[static_cast<std::size_t>(i)] && s.contacts[static_cast<std::size_t>(i)].face == k) {
        const Eigen::Vector3d q = P * (s.contacts[static_cast<std::size_t>(i)].centre - c_s);
        scatter += q * q.transpose();
      }
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(scatter, Eigen::ComputeFullU);
    // Extent along the principal direction (exact for two points: their distance).
    const double spread = std::sqrt(2.0 * svd.singularValues()(0) / n_s) * std::sqrt(2.0);
    if (spread > best_spread) {
      best_spread = spread;
      secondary = k;
      direction = svd.matrixU().col(0);
    }
  }
  if (secondary == 0 || best_spread < o.min_point_spread_m)
    return failure(LocalizationError::kCollinearPoints, secondary == 0 ? (primary == 1 ? 2 : 1) : secondary);
  const int tertiary = 6 - primary - secondary;
  Eigen::Vector3d n_sec = n_p.cross(direction).normalized();
  n_sec = outward(n_sec, st.mean_approach[static_cast<std::size_t>(secondary - 1)]);
  const Eigen::Vector3d n_ter = outward(n_p.cross(n_sec), st.mean_approach[static_cast<std::size_t>(tertiary - 1)]);

  m.n[static_cast<std::size_t>(primary - 1)] = n_p;
  m.n[static_cast<std::size_t>(secondary - 1)] = n_sec;
  m.n[static_cast<std::size_t>(tertiary - 1)] = n_ter;
  for (int k = 0; k < 3; ++k) {
    double sum = 0.0;
    int c = 0;
    for (int i = 0; i < s.count; ++i)
      if (used[static_cast<std::size_t>(i)] && s.contacts[static_cast<std::size_t>(i)].face == k + 1) {
        sum += m.n[static_cast<std::size_t>(k)].dot(s.contacts[static_cast<std::size_t>(i)].centre);
        ++c;
      }
    m.d[static_cast<std::size_t>(k)] = sum / c;
  }
  return LocalizationResult{};
}

// The centroid of the used contacts (the origin the joint model is linearised about).
Eigen::Vector3d centroid_of(const ContactSet& s, const Mask& used) noexcept {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  int total = 0;
  for (int i = 0; i < s.count; ++i)
    if (used[static_cast<std::size_t>(i)]) {
      c += s.contacts[static_cast<std::size_t>(i)].centre;
      ++total;
    }
  return c / std::max(total, 1);
}

// Gauss-Newton on the joint model. Residual r_i = n_f · (p_i - c) - d'_f about the centroid c.
int refine(const ContactSet& s, const Mask& used, const LocalizationOptions& o, JointModel& m) noexcept {
  const Eigen::Vector3d c = centroid_of(s, used);
  std::array<double, 3> dc;
  for (int k = 0; k < 3; ++k) dc[static_cast<std::size_t>(k)] = m.d[static_cast<std::size_t>(k)] - m.n[static_cast<std::size_t>(k)].dot(c);
  int it = 0;
  for (; it < o.max_iterations; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (int i = 0; i < s.count; ++i) {
      if (!used[static_cast<std::size_t>(i)]) continue;
      const FaceContact& fc = s.contacts[static_cast<std::size_t>(i)];
      const auto k = static_cast<std::size_t>(fc.face - 1);
      const Eigen::Vector3d q = fc.centre - c;
      const double r = m.n[k].dot(q) - dc[k];
      Eigen::Matrix<double, 6, 1> J = Eigen::Matrix<double, 6, 1>::Zero();
      J.head<3>() = m.n[k].cross(q);  // d(n·q)/dθ for n <- exp(θ) n
      if (o.enforce_level_face1) J.head<2>().setZero();  // yaw only: face 1 stays level
      J(3 + static_cast<int>(k)) = -1.0;
      H += J * J.transpose();
      g += J * r;
    }
    if (o.enforce_level_face1) H.block<2, 2>(0, 0) += Eigen::Matrix2d::Identity();
    const Eigen::Matrix<double, 6, 1> delta = -H.ldlt().solve(g);
    if (!delta.allFinite()) return -1;
    const Eigen::Matrix3d dR = exp_so3(delta.head<3>());
    for (int k = 0; k < 3; ++k) {
      m.n[static_cast<std::size_t>(k)] = (dR * m.n[static_cast<std::size_t>(k)]).normalized();
      dc[static_cast<std::size_t>(k)] += delta(3 + k);
    }
    if (delta.norm() < 1e-13) break;
  }
  // Re-orthonormalise (numerical drift) through the nearest rotation.
  Eigen::Matrix3d M;
  M.col(0) = m.n[1];
  M.col(1) = m.n[0].cross(m.n[1]);
  M.col(2) = m.n[0];
  const Eigen::Matrix3d R = nearest_rotation(M);
  const double s3 = m.n[2].dot(R.col(1)) >= 0.0 ? 1.0 : -1.0;
  m.n[0] = R.col(2);
  m.n[1] = R.col(0);
  m.n[2] = s3 * R.col(1);
  for (int k = 0; k < 3; ++k) m.d[static_cast<std::size_t>(k)] = dc[static_cast<std::size_t>(k)] + m.n[static_cast<std::size_t>(k)].dot(c);
  return it;
}

}  // namespace platehand::geometry::touch_fit
