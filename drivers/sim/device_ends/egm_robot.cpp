#include "drivers/sim/device_ends/egm_robot.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

namespace platehand::drivers::sim {

namespace {
std::int64_t realtime_ns() noexcept {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}
sockaddr_in address(const std::string& host, int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &a.sin_addr) != 1)
    throw std::runtime_error("simulated EGM controller: '" + host + "' is not an IPv4 address");
  return a;
}
}  // namespace

SimEgmRobot::SimEgmRobot(SimCell& cell, ArmId arm, const SimEgmRobotParams& params)
    : cell_(cell), arm_(arm), params_(params), rng_(params.seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(arm)),
      force_rng_(params.seed * 0xD1B54A32D192ED03ULL + static_cast<std::uint64_t>(arm) + 31) {
  sensor_addr_ = address(params_.sensor_address, params_.sensor_port);  // once: poll() sends to it every 4 ms
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) throw std::runtime_error(std::string("simulated EGM controller: socket: ") + std::strerror(errno));
  const int on = 1;
  ::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof on);  // the round trip by the kernel's receive stamp
  sockaddr_in a = address(params_.bind_address, params_.bind_port);
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd_);
    throw std::runtime_error("simulated EGM controller: bind " + params_.bind_address + ":" +
                             std::to_string(params_.bind_port) + ": " + why);
  }
  socklen_t len = sizeof a;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  bound_port_ = ntohs(a.sin_port);
}

SimEgmRobot::~SimEgmRobot() {
  if (fd_ >= 0) ::close(fd_);
}

void SimEgmRobot::receive(std::int64_t now_ns) {
  std::array<std::uint8_t, abb_egm::kMaxDatagramBytes + 1> buf{};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec))];
  for (;;) {
    iovec iov{buf.data(), buf.size()};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = control;
    m.msg_controllen = sizeof control;
    const ssize_t n = ::recvmsg(fd_, &m, 0);
    if (n < 0) return;  // EAGAIN: drained
    std::int64_t stamp = realtime_ns();
    for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c))
      if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
        timespec t{};
        std::memcpy(&t, CMSG_DATA(c), sizeof t);
        stamp = static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
      }
    abb_egm::SensorTarget t;
    if (codec_.decode_sensor(buf.data(), static_cast<std::size_t>(n), t) != abb_egm::DecodeError::kOk) {
      ++counters_.bad_messages;
      continue;
    }
    if (awaiting_reply_) {
      round_trip_.record(stamp - last_send_realtime_ns_);
      awaiting_reply_ = false;
    }
    if (session_stopped_) continue;  // EGM is over until RAPID runs it again
    ++counters_.targets;
    target_ = t.T_base_tcp;
    have_target_ = true;
    last_target_ns_ = now_ns;
    // K (x_t - x) + D (v_ref - v) is a spring on x_t + (D/K) v_ref: the cell's impedance.
    const double k = params_.servo_stiffness_n_per_m;
    const double d = 2.0 * params_.servo_damping_ratio * std::sqrt(k * cell_.arm_params(arm_).apparent_mass_kg);
    hal::ArmCommand c;
    c.mode = hal::ArmMode::kImpedance;
    c.impedance.T_base_tcp = target_;
    if (t.has_speed_ref) c.impedance.T_base_tcp.translation() += (d / k) * t.speed_ref.head<3>();
    c.impedance.stiffness << k, k, k, 0.0, 0.0, 0.0;
    c.impedance.damping << d, d, d, 0.0, 0.0, 0.0;
    c.impedance.force_limit_n = params_.servo_force_limit_n;
    if (!motors_off_) cell_.latch_arm_command(arm_, c);
  }
}

void SimEgmRobot::poll(std::int64_t now_ns) {
  if (next_send_ns_ < 0) {
    next_send_ns_ = now_ns;
    start_ns_ = now_ns;
    last_target_ns_ = now_ns;
  }
  receive(now_ns);
  const bool timed_out = have_target_ && now_ns - last_target_ns_ > static_cast<std::int64_t>(params_.comm_timeout_s * 1e9);
  if (!session_stopped_ && (timed_out || motors_off_)) {
    if (timed_out) {
      session_stopped_ = true;
      stopped_at_ns_ = now_ns;
      have_target_ = false;
      ++counters_.comm_timeouts;
    }
    hal::ArmCommand brake;  // kIdle: the cell brakes the arm where it is
    cell_.latch_arm_command(arm_, brake);
  }
  if (session_stopped_ && params_.restart_after_s >= 0.0 &&
      now_ns - stopped_at_ns_ >= static_cast<std::int64_t>(params_.restart_after_s * 1e9))
    session_stopped_ = false;  // RAPID's loop ran EGMRunPose again
  if (now_ns < next_send_ns_) return;
  const auto cycle_ns = static_cast<std::int64_t>(params_.cycle_s * 1e9);
  while (next_send_ns_ <= now_ns) next_send_ns_ += cycle_ns;  // a late poll skips, as a controller would not
  if (session_stopped_) return;  // the EGM instruction ended: no more EgmRobot
  if (now_ns < drop_until_ns_.load()) {
    ++counters_.dropped;
    ++seqno_;  // lost on the wire: the PC sees the gap
    return;
  }
  // Truth plus the wandering repeatability offset (an Ornstein-Uhlenbeck process).
  const double sigma = cell_.arm_params(arm_).noise.position_sigma_m;
  if (last_feedback_ns_ < 0) {
    std::normal_distribution<double> unit(0.0, sigma);
    feedback_error_m_ = Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
  } else if (sigma > 0.0) {
    const double a = std::exp(-static_cast<double>(now_ns - last_feedback_ns_) * 1e-9 / params_.feedback_error_correlation_s);
    std::normal_distribution<double> unit(0.0, sigma * std::sqrt(1.0 - a * a));
    feedback_error_m_ = a * feedback_error_m_ + Eigen::Vector3d(unit(rng_), unit(rng_), unit(rng_));
  }
  last_feedback_ns_ = now_ns;
  const ArmTruth& truth = cell_.arm_truth(arm_);
  hal::ArmState s;
  s.T_base_tcp.linear() = truth.R_base_tcp;
  s.T_base_tcp.translation() = truth.position_base_m + feedback_error_m_;
  abb_egm::RobotFeedback f;
  f.seqno = ++seqno_;
  f.tm_ms = static_cast<std::uint32_t>((now_ns - start_ns_) / 1'000'000);
  f.T_base_tcp = s.T_base_tcp;
  f.has_feedback_time = true;
  f.feedback_time_s = static_cast<double>(now_ns - start_ns_) * 1e-9;
  f.has_planned = have_target_;
  f.T_base_planned = target_;
  f.motors = motors_off_ ? abb_egm::MotorState::kOff : abb_egm::MotorState::kOn;
  f.mci = abb_egm::MciState::kRunning;
  f.rapid = abb_egm::RapidExecState::kRunning;
  // measuredForce: the controller's own estimate of the force on the tool (TCP frame).
  {
    std::normal_distribution<double> unit(0.0, cell_.arm_params(arm_).noise.force_sigma_n);
    const Eigen::Vector3d f_tcp = truth.R_base_tcp.transpose() * truth.contact_force_base_n;
    f.has_measured_force = true;
    f.measured_force_count = 6;
    for (int i = 0; i < 3; ++i) f.measured_force[static_cast<std::size_t>(i)] = f_tcp[i] + unit(force_rng_);
    f.measured_force[3] = f.measured_force[4] = f.measured_force[5] = 0.0;
  }
  f.mci_convergence_met = have_target_ && (s.T_base_tcp.translation() - target_.translation()).norm() < 0.5e-3;
  std::array<std::uint8_t, abb_egm::kMaxDatagramBytes> out{};
  const std::size_t bytes = codec_.encode_robot(f, out.data(), out.size());
  if (bytes == 0 || ::sendto(fd_, out.data(), bytes, 0, reinterpret_cast<const sockaddr*>(&sensor_addr_), sizeof sensor_addr_) !=
                        static_cast<ssize_t>(bytes)) {
    ++counters_.send_failures;
    return;
  }
  ++counters_.sent;
  last_send_realtime_ns_ = realtime_ns();
  awaiting_reply_ = true;
}

}  // namespace platehand::drivers::sim
