#include "geometry/hand_eye.hpp"

#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

namespace platehand::geometry {

namespace {

using Residuals = Eigen::VectorXd;

// Residual of observation i: measured B_i against the predicted X^-1 A_i^-1 Y.
void residual(const HandEyeObservation& o, const Pose& X, const Pose& Y, double w, double* out) {
  const Pose predicted = X.inverse() * o.T_R1_0_R1tool.inverse() * Y;
  const Vector6d d = boxminus(o.T_cam_marker, predicted);
  for (int k = 0; k < 3; ++k) out[k] = d(k);
  for (int k = 0; k < 3; ++k) out[3 + k] = w * d(3 + k);
}

Residuals all_residuals(const std::vector<HandEyeObservation>& obs, const Pose& X, const Pose& Y, double w) {
  Residuals r(static_cast<Eigen::Index>(6 * obs.size()));
  for (std::size_t i = 0; i < obs.size(); ++i) residual(obs[i], X, Y, w, r.data() + 6 * i);
  return r;
}

bool closed_form(const std::vector<HandEyeObservation>& obs, Pose& X, Pose& Y) {
  const auto n = static_cast<Eigen::Index>(obs.size());
  Eigen::MatrixXd K(9 * n, 18);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Matrix3d RA = obs[static_cast<std::size_t>(i)].T_R1_0_R1tool.linear();
    const Eigen::Matrix3d RB = obs[static_cast<std::size_t>(i)].T_cam_marker.linear();
    // vec(RA RX RB) = (RB^T ⊗ RA) vec(RX) must equal vec(RY).
    Eigen::Matrix<double, 9, 9> kron;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) kron.block<3, 3>(3 * a, 3 * b) = RB(b, a) * RA;
    K.block<9, 9>(9 * i, 0) = kron;
    K.block<9, 9>(9 * i, 9) = -Eigen::Matrix<double, 9, 9>::Identity();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(K, Eigen::ComputeFullV);
  const Eigen::VectorXd v = svd.matrixV().col(17);
  Eigen::Matrix3d RX = Eigen::Map<const Eigen::Matrix3d>(v.data());
  Eigen::Matrix3d RY = Eigen::Map<const Eigen::Matrix3d>(v.data() + 9);
  const double det = RX.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-12) return false;
  const double scale = std::copysign(1.0 / std::cbrt(std::abs(det)), det);
  RX = nearest_rotation(RX * scale);
  RY = nearest_rotation(RY * scale);
  // RA tX - tY = -tA - RA RX tB
  Eigen::MatrixXd M(3 * n, 6);
  Eigen::VectorXd rhs(3 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Pose& A = obs[static_cast<std::size_t>(i)].T_R1_0_R1tool;
    const Pose& B = obs[static_cast<std::size_t>(i)].T_cam_marker;
    M.block<3, 3>(3 * i, 0) = A.linear();
    M.block<3, 3>(3 * i, 3) = -Eigen::Matrix3d::Identity();
    rhs.segment<3>(3 * i) = -A.translation() - A.linear() * RX * B.translation();
  }
  const Eigen::VectorXd t = M.colPivHouseholderQr().solve(rhs);
  X = make_pose(RX, t.head<3>());
  Y = make_pose(RY, t.tail<3>());
  return X.matrix().allFinite() && Y.matrix().allFinite();
}

}  // namespace

HandEyeResult solve_hand_eye(const std::vector<HandEyeObservation>& obs, const HandEyeOptions& o) {
  HandEyeResult r;
  if (obs.size() < 3) {
    r.error = "need at least 3 observations, got " + std::to_string(obs.size());
    return r;
  }
  for (const auto& ob : obs)
    if (!ob.T_R1_0_R1tool.matrix().allFinite() || !ob.T_cam_marker.matrix().allFinite()) {
      r.error = "an observation is not finite";
      return r;
    }
  // Conditioning: spread of the tool rotations relative to the first one.
  Eigen::MatrixXd W(static_cast<Eigen::Index>(obs.size()), 3);
  const Eigen::Matrix3d R0 = obs[0].T_R1_0_R1tool.linear();
  for (std::size_t i = 0; i < obs.size(); ++i)
    W.row(static_cast<Eigen::Index>(i)) = log_so3(obs[i].T_R1_0_R1tool.linear() * R0.transpose()).transpose();
  W.rowwise() -= W.colwise().mean();
  const Eigen::JacobiSVD<Eigen::MatrixXd> wsvd(W);
  r.rotation_spread_rad = wsvd.singularValues() / std::sqrt(static_cast<double>(obs.size()));
  if (r.rotation_spread_rad(1) < o.min_rotation_spread_rad) {
    r.poorly_conditioned = true;
    r.conditioning_warning = "tool rotations span too little (RMS spread " +
                             std::to_string(rad_to_deg(r.rotation_spread_rad(0))) + ", " +
                             std::to_string(rad_to_deg(r.rotation_spread_rad(1))) + ", " +
                             std::to_string(rad_to_deg(r.rotation_spread_rad(2))) +
                             " deg): rotate the tool about at least two different axes";
  }
  Pose X, Y;
  if (!closed_form(obs, X, Y)) {
    r.error = "closed-form initialisation failed (degenerate rotations?)";
    return r;
  }
  r.closed_form_T_R1tool_cam = X;
  r.closed_form_T_R1_0_marker = Y;

  const double w = o.rotation_weight_m_per_rad;
  if (o.refine) {
    double lambda = 1e-3;
    Residuals res = all_residuals(obs, X, Y, w);
    double cost = res.squaredNorm();
    for (int it = 0; it < o.max_iterations; ++it) {
      r.iterations = it + 1;
      Eigen::MatrixXd J(res.size(), 12);
      const double h = 1e-7;
      for (int k = 0; k < 12; ++k) {
        Vector6d d = Vector6d::Zero();
        d(k % 6) = h;
        const Pose Xp = k < 6 ? boxplus(X, d) : X, Yp = k < 6 ? Y : boxplus(Y, d);
        const Pose Xm = k < 6 ? boxplus(X, -d) : X, Ym = k < 6 ? Y : boxplus(Y, -d);
        J.col(k) = (all_residuals(obs, Xp, Yp, w) - all_residuals(obs, Xm, Ym, w)) / (2 * h);
      }
      const Eigen::MatrixXd H = J.transpose() * J;
      const Eigen::VectorXd g = J.transpose() * res;
      bool improved = false;
      for (int tries = 0; tries < 10 && !improved; ++tries) {
        Eigen::MatrixXd Hd = H;
        Hd.diagonal() *= (1.0 + lambda);
        const Eigen::VectorXd step = -Hd.ldlt().solve(g);
        const Pose Xn = boxplus(X, step.head<6>());
        const Pose Yn = boxplus(Y, step.tail<6>());
        const Residuals rn = all_residuals(obs, Xn, Yn, w);
        if (rn.squaredNorm() < cost) {
          const double gain = cost - rn.squaredNorm();
          X = Xn;
          Y = Yn;
          res = rn;
          cost = rn.squaredNorm();
          lambda = std::max(lambda / 3.0, 1e-9);
          improved = true;
          if (gain < 1e-18 || step.norm() < 1e-12) it = o.max_iterations;
        } else {
          lambda *= 10.0;
        }
      }
      if (!improved) break;
    }
  }
  r.T_R1tool_cam = X;
  r.T_R1_0_marker = Y;
  double st = 0, sr = 0;
  for (const auto& ob : obs) {
    double e[6];
    residual(ob, X, Y, 1.0, e);
    const double et = Eigen::Vector3d(e[0], e[1], e[2]).norm();
    const double er = Eigen::Vector3d(e[3], e[4], e[5]).norm();
    r.residual_translation_m.push_back(et);
    r.residual_rotation_rad.push_back(er);
    st += et * et;
    sr += er * er;
  }
  r.rms_translation_m = std::sqrt(st / static_cast<double>(obs.size()));
  r.rms_rotation_rad = std::sqrt(sr / static_cast<double>(obs.size()));
  r.ok = true;
  return r;
}

}  // namespace platehand::geometry
