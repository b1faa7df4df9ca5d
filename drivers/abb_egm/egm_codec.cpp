#include "drivers/abb_egm/egm_codec.hpp"

#include <cmath>

#include "egm.pb.h"

namespace platehand::drivers::abb_egm {

namespace {

constexpr double kMaxPositionM = 100.0;
constexpr double kMaxJointRad = 20.0 * M_PI;
constexpr double kMaxLinearSpeedMps = 10.0;
constexpr double kMaxAngularSpeedRadps = 100.0;
constexpr double kDegPerRad = 180.0 / M_PI;

bool finite(double v) noexcept { return std::isfinite(v); }

DecodeError read_pose(const abb::egm::EgmPose& pose, Eigen::Isometry3d& out) {
  if (!pose.has_pos() || (!pose.has_orient() && !pose.has_euler())) return DecodeError::kNoPose;
  const auto& p = pose.pos();
  if (!finite(p.x()) || !finite(p.y()) || !finite(p.z())) return DecodeError::kNonFinite;
  const Eigen::Vector3d position(p.x() / kMmPerM, p.y() / kMmPerM, p.z() / kMmPerM);
  if (position.norm() > kMaxPositionM) return DecodeError::kOutOfRange;
  Eigen::Matrix3d R;
  if (pose.has_euler()) {  // the manual: Euler angles win when both are sent (degrees, ZYX about x y z)
    const auto& e = pose.euler();
    if (!finite(e.x()) || !finite(e.y()) || !finite(e.z())) return DecodeError::kNonFinite;
    R = (Eigen::AngleAxisd(e.z() / kDegPerRad, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(e.y() / kDegPerRad, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(e.x() / kDegPerRad, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
  } else {
    const auto& q = pose.orient();
    if (!finite(q.u0()) || !finite(q.u1()) || !finite(q.u2()) || !finite(q.u3())) return DecodeError::kNonFinite;
    Eigen::Quaterniond quat(q.u0(), q.u1(), q.u2(), q.u3());
    const double n = quat.norm();
    if (n < 0.9 || n > 1.1) return DecodeError::kBadQuaternion;  // rounding, not a different rotation
    R = quat.normalized().toRotationMatrix();
  }
  out = Eigen::Isometry3d::Identity();
  out.linear() = R;
  out.translation() = position;
  return DecodeError::kOk;
}

void write_pose(const Eigen::Isometry3d& T, abb::egm::EgmPose& pose) {
  auto* p = pose.mutable_pos();
  p->set_x(T.translation().x() * kMmPerM);
  p->set_y(T.translation().y() * kMmPerM);
  p->set_z(T.translation().z() * kMmPerM);
  const Eigen::Quaterniond q(T.linear());
  auto* o = pose.mutable_orient();
  o->set_u0(q.w());
  o->set_u1(q.x());
  o->set_u2(q.y());
  o->set_u3(q.z());
}

template <typename Message>
std::size_t serialize(const Message& m, std::uint8_t* out, std::size_t capacity) {
  const std::size_t n = m.ByteSizeLong();
  if (n > capacity || n > kMaxDatagramBytes) return 0;
  if (!m.SerializeToArray(out, static_cast<int>(n))) return 0;
  return n;
}

}  // namespace

const char* to_string(DecodeError e) noexcept {
  switch (e) {
    case DecodeError::kOk: return "ok";
    case DecodeError::kTooLarge: return "datagram too large for EGM";
    case DecodeError::kNotProtobuf: return "not an EGM message (protobuf parse failed or required fields missing)";
    case DecodeError::kNoHeader: return "no header or no sequence number";
    case DecodeError::kWrongMessageType: return "wrong header.mtype for this direction";
    case DecodeError::kNoPose: return "no cartesian pose";
    case DecodeError::kNonFinite: return "non-finite value";
    case DecodeError::kBadQuaternion: return "quaternion far from unit norm";
    case DecodeError::kOutOfRange: return "value out of range";
    case DecodeError::kTooManyValues: return "more joints or force values than an arm has";
  }
  return "unknown";
}

struct EgmCodec::Messages {
  abb::egm::EgmRobot robot;
  abb::egm::EgmSensor sensor;
};

EgmCodec::EgmCodec() : messages_(std::make_unique<Messages>()) {}
EgmCodec::~EgmCodec() = default;

DecodeError EgmCodec::decode_robot(const std::uint8_t* data, std::size_t size, RobotFeedback& out) {
  if (size > kMaxDatagramBytes) return DecodeError::kTooLarge;
  abb::egm::EgmRobot& m = messages_->robot;
  m.Clear();
  if (!m.ParseFromArray(data, static_cast<int>(size))) return DecodeError::kNotProtobuf;
  if (!m.has_header() || !m.header().has_seqno()) return DecodeError::kNoHeader;
  if (m.header().mtype() != abb::egm::EgmHeader::MSGTYPE_DATA) return DecodeError::kWrongMessageType;
  if (!m.has_feedback() || !m.feedback().has_cartesian()) return DecodeError::kNoPose;
  RobotFeedback r;
  r.seqno = m.header().seqno();
  r.tm_ms = m.header().tm();
  if (const DecodeError e = read_pose(m.feedback().cartesian(), r.T_base_tcp); e != DecodeError::kOk) return e;
  if (m.feedback().has_time()) {
    const auto& t = m.feedback().time();
    if (t.usec() >= 1'000'000 || t.sec() > 1'000'000'000'000ULL) return DecodeError::kOutOfRange;
    r.has_feedback_time = true;
    r.feedback_time_s = static_cast<double>(t.sec()) + static_cast<double>(t.usec()) * 1e-6;
  }
  if (m.feedback().has_joints()) {
    const auto& j = m.feedback().joints().joints();
    if (static_cast<std::size_t>(j.size()) > kMaxJoints) return DecodeError::kTooManyValues;
    for (int i = 0; i < j.size(); ++i) {
      if (!finite(j[i])) return DecodeError::kNonFinite;
      r.joints_rad[static_cast<std::size_t>(i)] = j[i] / kDegPerRad;
      if (std::abs(r.joints_rad[static_cast<std::size_t>(i)]) > kMaxJointRad) return DecodeError::kOutOfRange;
    }
    r.joint_count = static_cast<std::size_t>(j.size());
  }
  if (m.has_planned() && m.planned().has_cartesian()) {
    if (const DecodeError e = read_pose(m.planned().cartesian(), r.T_base_planned); e != DecodeError::kOk) return e;
    r.has_planned = true;
  }
  if (m.has_motorstate()) r.motors = static_cast<MotorState>(m.motorstate().state());
  if (m.has_mcistate()) r.mci = static_cast<MciState>(m.mcistate().state());
  r.mci_convergence_met = m.mciconvergencemet();
  if (m.has_rapidexecstate()) r.rapid = static_cast<RapidExecState>(m.rapidexecstate().state());
  if (m.has_measuredforce()) {
    const auto& f = m.measuredforce().force();
    if (static_cast<std::size_t>(f.size()) > r.measured_force.size()) return DecodeError::kTooManyValues;
    for (int i = 0; i < f.size(); ++i) {
      if (!finite(f[i])) return DecodeError::kNonFinite;
      r.measured_force[static_cast<std::size_t>(i)] = f[i];
    }
    r.measured_force_count = static_cast<std::size_t>(f.size());
    r.force_control_active = m.measuredforce().fcactive();
    r.has_measured_force = true;
  }
  if (m.has_utilizationrate()) {
    if (!finite(m.utilizationrate())) return DecodeError::kNonFinite;
    r.utilization_rate = m.utilizationrate();
  }
  out = r;
  return DecodeError::kOk;
}

std::size_t EgmCodec::encode_sensor(const SensorTarget& t, std::uint8_t* out, std::size_t capacity) {
  abb::egm::EgmSensor& m = messages_->sensor;
  m.Clear();
  auto* h = m.mutable_header();
  h->set_seqno(t.seqno);
  h->set_tm(t.tm_ms);
  h->set_mtype(abb::egm::EgmHeader::MSGTYPE_CORRECTION);
  write_pose(t.T_base_tcp, *m.mutable_planned()->mutable_cartesian());
  if (t.has_speed_ref) {
    auto* s = m.mutable_speedref()->mutable_cartesians();
    for (int i = 0; i < 3; ++i) s->add_value(t.speed_ref[i] * kMmPerM);
    for (int i = 3; i < 6; ++i) s->add_value(t.speed_ref[i] * kDegPerRad);
  }
  return serialize(m, out, capacity);
}

DecodeError EgmCodec::decode_sensor(const std::uint8_t* data, std::size_t size, SensorTarget& out) {
  if (size > kMaxDatagramBytes) return DecodeError::kTooLarge;
  abb::egm::EgmSensor& m = messages_->sensor;
  m.Clear();
  if (!m.ParseFromArray(data, static_cast<int>(size))) return DecodeError::kNotProtobuf;
  if (!m.has_header() || !m.header().has_seqno()) return DecodeError::kNoHeader;
  if (m.header().mtype() != abb::egm::EgmHeader::MSGTYPE_CORRECTION) return DecodeError::kWrongMessageType;
  if (!m.has_planned() || !m.planned().has_cartesian()) return DecodeError::kNoPose;
  SensorTarget t;
  t.seqno = m.header().seqno();
  t.tm_ms = m.header().tm();
  if (const DecodeError e = read_pose(m.planned().cartesian(), t.T_base_tcp); e != DecodeError::kOk) return e;
  if (m.has_speedref() && m.speedref().has_cartesians()) {
    const auto& v = m.speedref().cartesians().value();
    if (v.size() != 6) return v.size() > 6 ? DecodeError::kTooManyValues : DecodeError::kNoPose;
    for (int i = 0; i < 6; ++i) {
      if (!finite(v[i])) return DecodeError::kNonFinite;
      t.speed_ref[i] = i < 3 ? v[i] / kMmPerM : v[i] / kDegPerRad;
    }
    if (t.speed_ref.head<3>().norm() > kMaxLinearSpeedMps || t.speed_ref.tail<3>().norm() > kMaxAngularSpeedRadps)
      return DecodeError::kOutOfRange;
    t.has_speed_ref = true;
  }
  out = t;
  return DecodeError::kOk;
}

std::size_t EgmCodec::encode_robot(const RobotFeedback& f, std::uint8_t* out, std::size_t capacity) {
  abb::egm::EgmRobot& m = messages_->robot;
  m.Clear();
  auto* h = m.mutable_header();
  h->set_seqno(f.seqno);
  h->set_tm(f.tm_ms);
  h->set_mtype(abb::egm::EgmHeader::MSGTYPE_DATA);
  auto* fb = m.mutable_feedback();
  write_pose(f.T_base_tcp, *fb->mutable_cartesian());
  for (std::size_t i = 0; i < f.joint_count && i < kMaxJoints; ++i) fb->mutable_joints()->add_joints(f.joints_rad[i] * kDegPerRad);
  if (f.has_feedback_time) {
    const double sec = std::floor(f.feedback_time_s);
    fb->mutable_time()->set_sec(static_cast<std::uint64_t>(sec));
    fb->mutable_time()->set_usec(std::min<std::uint64_t>(999'999, static_cast<std::uint64_t>((f.feedback_time_s - sec) * 1e6)));
  }
  if (f.has_planned) write_pose(f.T_base_planned, *m.mutable_planned()->mutable_cartesian());
  m.mutable_motorstate()->set_state(static_cast<abb::egm::EgmMotorState::MotorStateType>(f.motors));
  m.mutable_mcistate()->set_state(static_cast<abb::egm::EgmMCIState::MCIStateType>(f.mci));
  m.set_mciconvergencemet(f.mci_convergence_met);
  m.mutable_rapidexecstate()->set_state(static_cast<abb::egm::EgmRapidCtrlExecState::RapidCtrlExecStateType>(f.rapid));
  if (f.has_measured_force) {
    auto* mf = m.mutable_measuredforce();
    mf->set_fcactive(f.force_control_active);
    for (std::size_t i = 0; i < f.measured_force_count && i < f.measured_force.size(); ++i) mf->add_force(f.measured_force[i]);
  }
  m.set_utilizationrate(f.utilization_rate);
  return serialize(m, out, capacity);
}

}  // namespace platehand::drivers::abb_egm
