#include "geometry/touch_fit.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace platehand::geometry::touch_fit {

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

// `start`: a model of nearly the same contacts (the fit of all of them). A subset whose
// closed-form start fails because one face's points are (near) collinear, say the three
// face-1 contacts left when a fourth, false one is removed, can still fix the pose jointly
// with the other faces: it starts from `start` instead, and the joint fit decides (a
// subset that really leaves the pose free does not converge).
SubsetFit solve_subset_model(const ContactSet& s, const Mask& used, const LocalizationOptions& o,
                             const JointModel* start) noexcept {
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

}  // namespace platehand::geometry::touch_fit
