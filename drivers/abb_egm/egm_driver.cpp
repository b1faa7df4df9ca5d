#include "drivers/abb_egm/egm_driver.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "rt/rt_setup.hpp"

namespace platehand::drivers::abb_egm {

namespace {
constexpr int kPollMs = 50;  // how often the I/O thread looks at its stop flag when nothing arrives

std::string errno_text(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

bool running(const RobotFeedback& f) noexcept {
  // A state the controller does not send counts as fine (older RobotWare omits some).
  return f.motors != MotorState::kOff && f.mci != MciState::kError && f.mci != MciState::kStopped &&
         f.rapid != RapidExecState::kStopped;
}
}  // namespace

EgmArmDriver::EgmArmDriver(const EgmParams& params, const rt::Clock& clock, hal::CommandLimits limits)
    : params_(params), clock_(clock), limits_(limits) {}

EgmArmDriver::~EgmArmDriver() {
  stop_io();
  if (fd_ >= 0) ::close(fd_);
}

hal::CallbackReturn EgmArmDriver::on_configure() {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    last_error_ = errno_text("socket");
    return hal::CallbackReturn::kError;
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(params_.port));
  inet_pton(AF_INET, params_.listen_address.c_str(), &a.sin_addr);  // checked when the params were parsed
  if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    last_error_ = errno_text(("bind " + params_.listen_address + ":" + std::to_string(params_.port)).c_str());
    ::close(fd_);
    fd_ = -1;
    return hal::CallbackReturn::kError;
  }
  socklen_t len = sizeof a;
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
  bound_port_ = ntohs(a.sin_port);
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn EgmArmDriver::on_activate() {
  io_stop_ = false;
  io_started_session_ = false;
  have_last_ = false;
  mode_ = hal::ArmMode::kIdle;
  admittance_velocity_.setZero();
  io_ = std::thread([this] { io_main(); });
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::microseconds(static_cast<std::int64_t>(params_.session_timeout_ms * 1e3));
  while (!io_started_session_.load(std::memory_order_acquire)) {
    if (std::chrono::steady_clock::now() > deadline) {
      stop_io();
      last_error_ = "no EgmRobot message on UDP " + params_.listen_address + ":" + std::to_string(bound_port_) + " within " +
                    std::to_string(static_cast<int>(params_.session_timeout_ms)) +
                    " ms: is RAPID running EGMActPose/EGMRunPose with its UC device pointed at this port?";
      return hal::CallbackReturn::kError;
    }
    if (pump_) pump_();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  // Hold where the arm is until the first command.
  latest_ = first_;
  target_.T_base_tcp = first_.T_base_tcp;
  target_.velocity.setZero();
  targets_.write_from_rt(target_);
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn EgmArmDriver::on_deactivate() {
  stop_io();
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn EgmArmDriver::on_cleanup() {
  stop_io();
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  return hal::CallbackReturn::kSuccess;
}

hal::CallbackReturn EgmArmDriver::on_error() {
  // Stop answering: the controller's CommTimeout stops the arm, which is its safe state.
  stop_io();
  return hal::CallbackReturn::kSuccess;
}

void EgmArmDriver::stop_io() {
  io_stop_ = true;
  if (io_.joinable()) io_.join();
}

void EgmArmDriver::io_main() {
  if (params_.io_priority > 0) {
    // The controller waits for each answer: the I/O thread runs just below the RT loop.
    rt::RtSetupOptions o;
    o.fifo_priority = params_.io_priority;
    o.prefault_stack_bytes = 64 * 1024;
    o.lock_memory = false;  // the loop's set-up locks the process's memory
    if (!rt::configure_realtime_thread(o).fifo_set) io_priority_refused_.store(true, std::memory_order_relaxed);
  }
  EgmCodec codec;
  std::array<std::uint8_t, kMaxDatagramBytes + 1> in{};
  std::array<std::uint8_t, kMaxDatagramBytes> out{};
  sockaddr_in peer{};
  bool have_peer = false;
  bool have_previous = false;
  std::uint32_t previous_seqno = 0;
  double previous_time_s = 0.0;
  Eigen::Isometry3d previous_pose = Eigen::Isometry3d::Identity();
  hal::Vector6d velocity = hal::Vector6d::Zero();
  Target target;
  bool have_target = false;
  std::uint32_t reply_seqno = 0;
  std::uint64_t sequence = 0;
  const std::int64_t start_ns = clock_.now_ns();
  while (!io_stop_.load(std::memory_order_relaxed)) {
    pollfd p{fd_, POLLIN, 0};
    const int ready = ::poll(&p, 1, kPollMs);
    if (ready <= 0) continue;
    sockaddr_in from{};
    socklen_t from_len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, in.data(), in.size(), 0, reinterpret_cast<sockaddr*>(&from), &from_len);
    if (n < 0) continue;
    const std::int64_t received_ns = clock_.now_ns();
    RobotFeedback f;
    const DecodeError e = codec.decode_robot(in.data(), static_cast<std::size_t>(n), f);
    if (e != DecodeError::kOk) {
      counters_.decode_errors[static_cast<std::size_t>(e)].fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    counters_.received.fetch_add(1, std::memory_order_relaxed);
    if (have_peer && (from.sin_addr.s_addr != peer.sin_addr.s_addr || from.sin_port != peer.sin_port)) {
      counters_.peer_changes.fetch_add(1, std::memory_order_relaxed);
      have_previous = false;  // a new session: its seqno and clock start again
    }
    peer = from;
    have_peer = true;
    // EGM sends no velocity: difference the pose over the controller's own time stamps.
    const double t_s = f.has_feedback_time ? f.feedback_time_s : f.tm_ms * 1e-3;
    if (have_previous) {
      const std::uint32_t gap = f.seqno - previous_seqno;  // wraps like the controller's counter
      if (gap > 1 && gap < 1000) counters_.lost.fetch_add(gap - 1, std::memory_order_relaxed);
      double dt = t_s - previous_time_s;
      if (!(dt > 1e-4 && dt < 0.5)) dt = gap >= 1 && gap < 1000 ? gap * kFastestCycleS : kFastestCycleS;
      hal::Vector6d raw;
      raw.head<3>() = (f.T_base_tcp.translation() - previous_pose.translation()) / dt;
      const Eigen::AngleAxisd w(f.T_base_tcp.linear() * previous_pose.linear().transpose());
      raw.tail<3>() = w.axis() * (w.angle() / dt);
      const double alpha = 1.0 - std::exp(-2.0 * M_PI * params_.velocity_filter_hz * dt);
      velocity += alpha * (raw - velocity);
    }
    previous_pose = f.T_base_tcp;
    previous_time_s = t_s;
    previous_seqno = f.seqno;
    have_previous = true;
    Sample s;
    s.sequence = ++sequence;
    s.stamp_ns = received_ns;
    s.T_base_tcp = f.T_base_tcp;
    s.twist = velocity;
    s.running = running(f);
    // RobotWare 7's measuredForce (force control or an F/T option): the force watch's input.
    if (f.has_measured_force && f.measured_force_count >= 3) {
      for (std::size_t i = 0; i < 6; ++i) s.measured_wrench[static_cast<Eigen::Index>(i)] = i < f.measured_force_count ? f.measured_force[i] : 0.0;
      s.has_measured_wrench = s.measured_wrench.allFinite();
    }
    if (!s.running) counters_.not_running.fetch_add(1, std::memory_order_relaxed);
    if (!io_started_session_.load(std::memory_order_relaxed)) {
      first_ = s;
      // Until activate() has set the first target, hold the feedback pose.
      target.T_base_tcp = f.T_base_tcp;
      have_target = true;
      io_started_session_.store(true, std::memory_order_release);
    }
    samples_.write_from_non_rt(s);
    // Answer at once with the newest target.
    Target newest;
    if (targets_.read_from_non_rt(newest)) {
      target = newest;
      have_target = true;
    }
    if (!have_target) continue;
    SensorTarget reply;
    reply.seqno = ++reply_seqno;
    reply.tm_ms = static_cast<std::uint32_t>((received_ns - start_ns) / 1'000'000);
    reply.T_base_tcp = target.T_base_tcp;
    reply.has_speed_ref = params_.send_speed_ref;
    reply.speed_ref = target.velocity;
    const std::size_t bytes = codec.encode_sensor(reply, out.data(), out.size());
    if (bytes == 0 || ::sendto(fd_, out.data(), bytes, 0, reinterpret_cast<const sockaddr*>(&peer), sizeof peer) !=
                          static_cast<ssize_t>(bytes)) {
      counters_.send_failures.fetch_add(1, std::memory_order_relaxed);
      continue;
    }
    counters_.replies_sent.fetch_add(1, std::memory_order_relaxed);
    reply_latency_.record(clock_.now_ns() - received_ns);
  }
}

hal::ReturnType EgmArmDriver::read(const hal::CycleInfo&, hal::ArmState& state) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  Sample s;
  if (samples_.read_from_rt(s)) latest_ = s;
  state.header.sequence = latest_.sequence;
  state.header.stamp_ns = latest_.stamp_ns;
  state.T_base_tcp = latest_.T_base_tcp;
  state.tcp_twist = latest_.twist;
  state.measured_wrench = latest_.measured_wrench;
  state.has_measured_wrench = latest_.has_measured_wrench;
  state.active_mode = mode_;
  // Motors off or the EGM instruction stopped: the arm does not follow; say so each cycle.
  return latest_.running ? hal::ReturnType::kOk : hal::ReturnType::kError;
}

hal::ReturnType EgmArmDriver::write(const hal::CycleInfo& cycle, const hal::ArmCommand& command) noexcept {
  if (!is_active()) return hal::ReturnType::kError;
  const std::int64_t now = cycle.now_ns;
  const double dt_since = have_last_ ? static_cast<double>(now - last_write_ns_) * 1e-9 : 0.0;
  const hal::CommandCheck check = hal::check_arm_command(command, have_last_ ? &last_accepted_ : nullptr, dt_since, limits_);
  if (check != hal::CommandCheck::kOk) {
    ++counters_.rejected_commands;
    last_rejection_ = check;
    return hal::ReturnType::kError;  // the previous target stays: hold, never pass garbage on
  }
  const double dt = static_cast<double>(cycle.period_ns) * 1e-9;
  // speedRef is the target's real rate: after missed cycles the caller's trajectory moved
  // on by several periods, and dividing by one would send several times the speed.
  const double dt_velocity = have_last_ ? std::clamp(dt_since, 0.5 * dt, 20.0 * dt) : dt;
  const Eigen::Vector3d previous = target_.T_base_tcp.translation();
  switch (command.mode) {
    case hal::ArmMode::kIdle:
      // Brakes are the controller's; over EGM, idle holds the last target still.
      target_.velocity.setZero();
      admittance_velocity_.setZero();
      break;
    case hal::ArmMode::kPosition: {
      target_.T_base_tcp = command.position.T_base_tcp;
      const Eigen::Vector3d v = dt_velocity > 0.0
                                    ? Eigen::Vector3d((target_.T_base_tcp.translation() - previous) / dt_velocity)
                                    : Eigen::Vector3d::Zero();
      target_.velocity.head<3>() = v;
      target_.velocity.tail<3>().setZero();
      admittance_velocity_ = v;  // a switch to impedance starts from this motion, without a jump
      break;
    }
    case hal::ArmMode::kImpedance: {
      const auto& imp = command.impedance;
      if (mode_ != hal::ArmMode::kImpedance && mode_ != hal::ArmMode::kPosition) admittance_velocity_.setZero();
      const Eigen::Vector3d x = target_.T_base_tcp.translation();
      Eigen::Vector3d spring = imp.stiffness.head<3>().cwiseProduct(imp.T_base_tcp.translation() - x);
      const double spring_n = spring.norm();
      if (spring_n > imp.force_limit_n) spring *= imp.force_limit_n / spring_n;
      const Eigen::Vector3d force = spring - imp.damping.head<3>().cwiseProduct(admittance_velocity_) +
                                    imp.measured_wrench_base.head<3>();
      // Semi-implicit Euler at the nominal period: stable for the touch routine's gains at
      // 1 kHz (w dt << 1); after a missed cycle the admittance lags real time, never jumps.
      admittance_velocity_ += force / params_.admittance_mass_kg * dt;
      target_.T_base_tcp.translation() = x + admittance_velocity_ * dt;
      target_.T_base_tcp.linear() = imp.T_base_tcp.linear();
      target_.velocity.head<3>() = admittance_velocity_;
      target_.velocity.tail<3>().setZero();
      break;
    }
  }
  mode_ = command.mode;
  targets_.write_from_rt(target_);
  last_accepted_ = command;
  have_last_ = true;
  last_write_ns_ = now;
  return hal::ReturnType::kOk;
}

}  // namespace platehand::drivers::abb_egm
