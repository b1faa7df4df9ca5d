#pragma once
// hal::ArmInterface over ABB Externally Guided Motion (pose guidance, UDP + protobuf).
//
//   configure  (non-RT): bind the UDP port the controller's UC device sends to.
//   activate   (non-RT): start the I/O thread and wait for the first EgmRobot (RAPID's
//                        EGMRunPose must be running); the first target is that pose.
//   read       (RT):     the newest feedback sample from the I/O thread. EGM sends every
//                        4 ms, so at 1 kHz three cycles in four see the same sample (same
//                        sequence); the StreamMonitor calls it stale after stale_after_ms.
//   write      (RT):     check the command (hal::check_arm_command), turn it into the pose
//                        target, hand it to the I/O thread.
//   deactivate (non-RT): stop answering; the controller's CommTimeout then ends the session.
//
// The I/O thread (non-RT) owns the socket: it decodes each EgmRobot, differences the
// pose into a velocity (EGM sends none), publishes the sample, and answers at once with
// an EgmSensor carrying the newest target. Protobuf allocates, so it never runs on the
// RT thread; the two sides meet only in wait-free mailboxes.
//
// Impedance mode. EGM takes positions only, so CartesianImpedanceTarget is realised as
// an admittance in write(): a virtual mass (admittance_mass_kg) on the commanded spring
// and damper, driven by the command's measured_wrench_base from the F/T stream,
// integrated at the loop rate; its position is the EGM target. At a contact the wrench
// stops the virtual mass, the arm follows, and the feedback velocity crosses zero, as
// the touch routine expects. Rotation is not admittance-controlled: the orientation goes
// straight to the target's. The alternative is ABB's SoftMove (Cartesian soft servo in
// the robot controller) with EGM streaming the impedance target as a plain position;
// it needs no wrench here but makes the contact stiffness the controller's, not ours.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <thread>

#include "drivers/abb_egm/egm_codec.hpp"
#include "drivers/abb_egm/egm_params.hpp"
#include "hal/arm.hpp"
#include "hal/command_check.hpp"
#include "rt/clock.hpp"
#include "rt/cycle_stats.hpp"
#include "rt/handoff.hpp"

namespace platehand::drivers::abb_egm {

// Counted, never thrown. Written by the I/O thread (relaxed atomics) unless marked RT.
struct EgmCounters {
  std::atomic<std::uint64_t> received{0};           // decoded EgmRobot messages
  std::atomic<std::uint64_t> lost{0};               // seqno gaps: EgmRobot messages that never arrived
  std::atomic<std::uint64_t> replies_sent{0};
  std::atomic<std::uint64_t> send_failures{0};
  std::atomic<std::uint64_t> not_running{0};        // feedback with motors off, MCI not running or RAPID stopped
  std::atomic<std::uint64_t> peer_changes{0};       // EgmRobot from a new address (controller restarted)
  std::array<std::atomic<std::uint64_t>, kDecodeErrorCount> decode_errors{};
  std::uint64_t rejected_commands = 0;              // RT
};

class EgmArmDriver final : public hal::ArmInterface {
 public:
  EgmArmDriver(const EgmParams& params, const rt::Clock& clock, hal::CommandLimits limits = {});
  ~EgmArmDriver() override;

  [[nodiscard]] hal::ReturnType read(const hal::CycleInfo& cycle, hal::ArmState& state) noexcept override;         // RT
  [[nodiscard]] hal::ReturnType write(const hal::CycleInfo& cycle, const hal::ArmCommand& command) noexcept override;  // RT

  // Non-RT: called while activate() waits for the first EgmRobot, so an in-process
  // simulated controller can stream.
  void set_bring_up_pump(std::function<void()> pump) { pump_ = std::move(pump); }

  const EgmCounters& counters() const noexcept { return counters_; }
  std::string last_error() const override { return last_error_; }  // why a transition failed
  hal::CommandCheck last_rejection() const noexcept { return last_rejection_; }
  // Receive-to-reply time of each EgmRobot in the I/O thread (what this side adds to the
  // controller's round trip). Read after deactivate().
  const rt::LatencyHistogram& reply_latency() const noexcept { return reply_latency_; }
  const EgmParams& params() const noexcept { return params_; }
  int bound_port() const noexcept { return bound_port_; }
  // The OS refused SCHED_FIFO for the I/O thread (no CAP_SYS_NICE / rtprio limit): it runs
  // with normal scheduling, and answers late under load.
  bool io_priority_refused() const noexcept { return io_priority_refused_.load(std::memory_order_relaxed); }  // the port actually bound (params.port, or the OS's pick for 0)

 private:
  // One feedback sample, I/O thread -> RT.
  struct Sample {
    std::uint64_t sequence = 0;
    std::int64_t stamp_ns = 0;
    Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();
    hal::Vector6d twist = hal::Vector6d::Zero();
    bool running = false;  // motors on, MCI running, RAPID running
    hal::Vector6d measured_wrench = hal::Vector6d::Zero();  // measuredForce, when the robot sends it
    bool has_measured_wrench = false;
  };
  // The pose target, RT -> I/O thread.
  struct Target {
    Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();
    hal::Vector6d velocity = hal::Vector6d::Zero();
  };

  hal::CallbackReturn on_configure() override;
  hal::CallbackReturn on_activate() override;
  hal::CallbackReturn on_deactivate() override;
  hal::CallbackReturn on_cleanup() override;
  hal::CallbackReturn on_error() override;
  void io_main();
  void stop_io();

  EgmParams params_;
  const rt::Clock& clock_;
  hal::CommandLimits limits_;
  int fd_ = -1;
  int bound_port_ = 0;
  std::thread io_;
  std::atomic<bool> io_stop_{false};
  std::atomic<bool> io_started_session_{false};
  std::atomic<bool> io_priority_refused_{false};
  rt::SampleBuffer<Sample> samples_;
  rt::StateBuffer<Target> targets_;
  EgmCounters counters_;
  rt::LatencyHistogram reply_latency_;
  std::string last_error_;
  std::function<void()> pump_;

  // RT side.
  Sample latest_;
  hal::ArmCommand last_accepted_;
  bool have_last_ = false;
  std::int64_t last_write_ns_ = 0;
  hal::ArmMode mode_ = hal::ArmMode::kIdle;
  Target target_;
  Eigen::Vector3d admittance_velocity_ = Eigen::Vector3d::Zero();
  hal::CommandCheck last_rejection_ = hal::CommandCheck::kOk;
  // The I/O thread's first feedback pose, for activate() to start the target from.
  Sample first_;
};

}  // namespace platehand::drivers::abb_egm
