#include "geometry/touch_localization.hpp"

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

namespace {

using Mask = std::array<bool, kMaxContacts>;  // true = point is used

struct FaceStats {
  std::array<int, 3> count{};
  std::array<Eigen::Vector3d, 3> mean_approach{};  // unit
};

LocalizationResult failure(LocalizationError e, int face = 0) noexcept {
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

// Joint model: rotation (three orthogonal outward normals) + three centre-plane offsets.
struct JointModel {
  std::array<Eigen::Vector3d, 3> n;
  std::array<double, 3> d;
};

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

// d(residual of contact i)/d(rotation, three offsets) of the joint model about `c`.
Eigen::Matrix<double, 6, 1> contact_jacobian(const ContactSet& s, const LocalizationOptions& o, const JointModel& m,
                                             const Eigen::Vector3d& c, int i) noexcept {
  const FaceContact& fc = s.contacts[static_cast<std::size_t>(i)];
  const auto k = static_cast<std::size_t>(fc.face - 1);
  Eigen::Matrix<double, 6, 1> J = Eigen::Matrix<double, 6, 1>::Zero();
  J.head<3>() = m.n[k].cross(fc.centre - c);
  if (o.enforce_level_face1) J.head<2>().setZero();
  J(3 + static_cast<int>(k)) = -1.0;
  return J;
}

// J^T J of the joint model over the used contacts, about `c` (the level-face-1 option pins
// roll and pitch with an identity block).
Eigen::Matrix<double, 6, 6> joint_hessian(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                                          const JointModel& m, const Eigen::Vector3d& c) noexcept {
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  for (int i = 0; i < s.count; ++i)
    if (used[static_cast<std::size_t>(i)]) {
      const Eigen::Matrix<double, 6, 1> J = contact_jacobian(s, o, m, c, i);
      H += J * J.transpose();
    }
  if (o.enforce_level_face1) H.block<2, 2>(0, 0) += Eigen::Matrix2d::Identity();
  return H;
}

// Does the subset fix all six parameters of the joint model about `m`? The Hessian's
// smallest eigenvalue against its largest, in units where rotation is scaled by the
// contacts' spread: a subset whose every face-1 contact lies on one line, with nothing else
// to fix the roll about it, is not.
bool well_conditioned(const ContactSet& s, const Mask& used, const LocalizationOptions& o, const JointModel& m) noexcept {
  const Eigen::Vector3d c = centroid_of(s, used);
  const Eigen::Matrix<double, 6, 6> H = joint_hessian(s, used, o, m, c);
  double spread_sq = 0.0;
  int n = 0;
  for (int i = 0; i < s.count; ++i)
    if (used[static_cast<std::size_t>(i)]) {
      spread_sq += (s.contacts[static_cast<std::size_t>(i)].centre - c).squaredNorm();
      ++n;
    }
  if (n == 0 || spread_sq <= 0.0) return false;
  // Rotation columns in metres at the contacts' RMS radius, so the two blocks compare.
  const double scale = std::sqrt(spread_sq / n);
  Eigen::Matrix<double, 6, 6> D = Eigen::Matrix<double, 6, 6>::Identity();
  D.block<3, 3>(0, 0) /= scale;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(D * H * D, Eigen::EigenvaluesOnly);
  const auto& ev = eig.eigenvalues();
  return ev(5) > 0.0 && ev(0) > 1e-4 * ev(5);
}

// The corner's position covariance, propagated from the joint model's parameter covariance
// (contact_noise^2 H^-1 about the centroid): n_k . dx = d(offset_k) + dtheta . (n_k x (c - x)).
// Also the face whose contacts, one more of them, would shrink it most (to touch again).
double predicted_corner_error(const ContactSet& s, const Mask& used, const LocalizationOptions& o, const JointModel& m,
                              const Eigen::Vector3d& corner, int* weakest_face) noexcept {
  const Eigen::Vector3d c = centroid_of(s, used);
  const Eigen::Matrix<double, 6, 6> H = joint_hessian(s, used, o, m, c);
  Eigen::Matrix3d N;
  Eigen::Matrix<double, 3, 6> G = Eigen::Matrix<double, 3, 6>::Zero();
  for (int k = 0; k < 3; ++k) {
    N.row(k) = m.n[static_cast<std::size_t>(k)].transpose();
    G.block<1, 3>(k, 0) = m.n[static_cast<std::size_t>(k)].cross(c - corner).transpose();
    G(k, 3 + k) = 1.0;
  }
  const Eigen::Matrix<double, 3, 6> A = N.partialPivLu().solve(G);
  auto trace_of = [&](const Eigen::Matrix<double, 6, 6>& h) {
    const double t = (A * h.ldlt().solve(A.transpose())).trace() * o.contact_noise_m * o.contact_noise_m;
    return std::isfinite(t) && t >= 0.0 ? std::sqrt(t) : 1e9;
  };
  const double e = trace_of(H);
  if (weakest_face != nullptr) {
    // A copy of each face's used contacts counted twice: the face whose second look helps most.
    double best = e;
    *weakest_face = 1;
    for (int f = 1; f <= 3; ++f) {
      Eigen::Matrix<double, 6, 6> h = H;
      for (int i = 0; i < s.count; ++i)
        if (used[static_cast<std::size_t>(i)] && s.contacts[static_cast<std::size_t>(i)].face == f) {
          const Eigen::Matrix<double, 6, 1> J = contact_jacobian(s, o, m, c, i);
          h += J * J.transpose();
        }
      const double ef = trace_of(h);
      if (ef < best) {
        best = ef;
        *weakest_face = f;
      }
    }
  }
  return e;
}

// Full solve on a subset: init, refine, frame, residuals.
struct SubsetFit {
  LocalizationResult r;
  JointModel m;
};
// `start`: a model of nearly the same contacts (the fit of all of them). A subset whose
// closed-form start fails because one face's points are (near) collinear, say the three
// face-1 contacts left when a fourth, false one is removed, can still fix the pose jointly
// with the other faces: it starts from `start` instead, and the joint fit decides (a
// subset that really leaves the pose free does not converge).
SubsetFit solve_subset_model(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                             const JointModel* start = nullptr) noexcept {
  SubsetFit f;
  f.r = initialise(s, used, o, f.m);
  if (f.r.error == LocalizationError::kCollinearPoints && start != nullptr) {
    f.m = *start;
    for (int k = 0; k < 3; ++k) {
      double sum = 0.0;
      int c = 0;
      for (int i = 0; i < s.count; ++i)
        if (used[static_cast<std::size_t>(i)] && s.contacts[static_cast<std::size_t>(i)].face == k + 1) {
          sum += f.m.n[static_cast<std::size_t>(k)].dot(s.contacts[static_cast<std::size_t>(i)].centre);
          ++c;
        }
      if (c > 0) f.m.d[static_cast<std::size_t>(k)] = sum / c;
    }
    if (!well_conditioned(s, used, o, f.m)) return f;  // the subset leaves the pose free: keep the error
    f.r = LocalizationResult{};
  }
  if (!f.r.ok()) return f;
  const int iterations = refine(s, used, o, f.m);
  if (iterations < 0) {
    f.r = failure(LocalizationError::kNoConvergence);
    return f;
  }
  f.r.iterations = iterations;
  finish_frame(s, used, f.m.n, f.m.d, f.r);
  // The corner of the sphere-centre planes: the true corner plus a radius along each normal.
  Eigen::Vector3d centre_corner = f.r.T_ref_inst.translation();
  for (const Eigen::Vector3d& n : f.m.n) centre_corner += n * s.probe_radius_m;
  f.r.predicted_corner_error_m = predicted_corner_error(s, used, o, f.m, centre_corner, nullptr);
  return f;
}

// Variance of the fit's prediction at contact i, in units of one contact's noise variance
// (J_i^T H^-1 J_i of the linearised joint model). A contact the remaining ones barely
// constrain (a side face carrying the tilt) has a large factor: its deletion residual is
// mostly amplified noise, and is judged by that.
double prediction_factor(const ContactSet& s, const Mask& used, const LocalizationOptions& o, const JointModel& m,
                         int index) noexcept {
  const Eigen::Vector3d c = centroid_of(s, used);
  const Eigen::Matrix<double, 6, 6> H = joint_hessian(s, used, o, m, c);
  const Eigen::Matrix<double, 6, 1> J = contact_jacobian(s, o, m, c, index);
  const double g = J.dot(H.ldlt().solve(J));
  return std::isfinite(g) && g >= 0.0 ? g : 1e12;
}

double max_abs_residual(const ContactSet& s, const Mask& used, const LocalizationResult& r, int* worst) noexcept {
  double worst_value = 0.0;
  for (int i = 0; i < s.count; ++i)
    if (used[static_cast<std::size_t>(i)] && std::abs(r.residuals_m[static_cast<std::size_t>(i)]) > worst_value) {
      worst_value = std::abs(r.residuals_m[static_cast<std::size_t>(i)]);
      if (worst) *worst = i;
    }
  return worst_value;
}

// Perpendicularity and approach checks on the final fit.
LocalizationResult check_geometry(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                                  LocalizationResult r, bool include_tilt) noexcept {
  const FaceStats st = face_stats(s, used);
  const double approach_cos = std::cos(deg_to_rad(10.0) + o.max_face_angle_error_rad);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d& n = r.outward_normals[static_cast<std::size_t>(k)];
    // The probe moved against the face normal (within tolerance)...
    if (-st.mean_approach[static_cast<std::size_t>(k)].dot(n) < approach_cos)
      return failure(LocalizationError::kNonOrthogonalFaces, k + 1);
    // ...and a face with its own plane agrees with the perpendicular model.
    Eigen::Vector3d own, centroid;
    int count = 0;
    if (fit_plane(s, used, k + 1, o.collinear_ratio, own, centroid, count) &&
        std::acos(std::clamp(std::abs(own.dot(n)), 0.0, 1.0)) > o.max_face_angle_error_rad)
      return failure(LocalizationError::kNonOrthogonalFaces, k + 1);
  }
  if (include_tilt && !o.enforce_level_face1 && r.tilt_rad > o.max_tilt_rad)
    return failure(LocalizationError::kTiltExceeded, 1);
  return r;
}

// How far apart two corner poses put the points of a 50 mm cube at the corner.
double pose_disagreement_m(const Pose& a, const Pose& b) noexcept {
  double worst = 0.0;
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.05, 0, 0), Eigen::Vector3d(0, 0.05, 0),
                                  Eigen::Vector3d(0, 0, 0.05)})
    worst = std::max(worst, (a * p - b * p).norm());
  return worst;
}

// The last check on an answer: a pose the used contacts' layout cannot fix to within
// max_predicted_corner_error_m (say three face-1 contacts left nearly in a line once a
// false fourth is removed) is refused, naming the face whose touches would help most.
LocalizationResult refuse_if_poorly_constrained(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                                                LocalizationResult r) noexcept {
  if (!r.ok() || r.predicted_corner_error_m <= o.max_predicted_corner_error_m) return r;
  JointModel m;
  m.n = r.outward_normals;
  m.d = r.face_offsets_m;
  Eigen::Vector3d centre_corner = r.T_ref_inst.translation();
  for (const Eigen::Vector3d& n : m.n) centre_corner += n * s.probe_radius_m;
  int face = 1;
  (void)predicted_corner_error(s, used, o, m, centre_corner, &face);
  // With a false contact removed, its face is named first: touching it again gives the
  // layout back its missing contact. The face whose touches would help most is added.
  int named_face = face;
  for (int i = 0; i < s.count; ++i)
    if (r.is_outlier[static_cast<std::size_t>(i)]) {
      named_face = s.contacts[static_cast<std::size_t>(i)].face;
      break;
    }
  LocalizationResult f = failure(LocalizationError::kPoorlyConstrained, named_face);
  f.retouch_face = r.retouch_face;  // the outliers' faces, if any
  f.retouch_face[static_cast<std::size_t>(face - 1)] = true;
  f.is_outlier = r.is_outlier;
  f.outlier_count = r.outlier_count;
  f.residuals_m = r.residuals_m;
  f.predicted_corner_error_m = r.predicted_corner_error_m;
  return f;
}

}  // namespace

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
