#pragma once
// The non-RT end of the RT thread: the station executor's only way to move the arms,
// touch and grip. Every call writes the controller's command buffer and then waits,
// on the non-RT side, while the RT thread keeps cycling: under the virtual clock by
// granting it loop time (lockstep, deterministic); under the real clock by polling the
// status buffer. Nothing here is reachable from the RT thread.
#include <chrono>
#include <cstdint>
#include <future>
#include <optional>
#include <string>
#include <thread>

#include "fsm/controller_cycle.hpp"
#include "fsm/executor/job_runner.hpp"
#include "rt/loop_thread.hpp"

namespace platehand::fsm::executor {

class ControllerLink {
 public:
  ControllerLink(rt::RtLoopThread& loop, ControllerCycle& cycle)
      : loop_(loop), cycle_(cycle), start_ns_(loop.clock().now_ns()) {
    command_.r1_gripper.width_m = ControllerCycle::kR1ToolGripWidthM;
    command_.r1_gripper.force_n = ControllerCycle::kR1ToolGripForceN;
  }

  // Blocking until the request ends or `timeout_s` of loop time passes (then kTimeout).
  MoveStatus move_r1(const Eigen::Isometry3d& T_R1base_goal, double tolerance_m, double timeout_s = 60.0);
  MoveStatus move_r2(const Eigen::Isometry3d& T_R2base_goal, double tolerance_m, double timeout_s = 60.0);
  // R2's insertion: towards `T_R2base_goal` (past the seat) at `speed_mps`, ending with
  // kContact where R2's robot measures more than `stop_force_n` (or kArrived: nothing met).
  MoveStatus insert_r2(const Eigen::Isometry3d& T_R2base_goal, double stop_force_n, double speed_mps, double timeout_s = 60.0);
  TouchResult touch_r1(const TouchRequest& request, double timeout_s = 60.0);
  // Takes effect at the next cycle; the gripper is written every cycle from then on.
  void command_gripper(const hal::GripperCommand& command);
  // Let `seconds` of loop time pass with every arm holding (at least one cycle).
  void hold_for(double seconds);

  // Runs `job` on the job thread while the loop keeps cycling (the arms hold). Under the
  // virtual clock the result reaches the caller `budget_s` of loop time after the hand-off,
  // however long the job really took, so runs stay deterministic. A job that has not
  // finished within kJobWallTimeoutS of wall time gives nullopt: the caller fails the step
  // instead of waiting for ever. The job must own what it reads (capture by value), since
  // it may still run after this returns.
  static constexpr double kJobWallTimeoutS = 60.0;
  template <typename F>
  auto run_job(JobRunner& jobs, F&& job, double budget_s, double wall_timeout_s = kJobWallTimeoutS)
      -> std::optional<decltype(job())> {
    auto result = jobs.submit(std::forward<F>(job));
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                                 std::chrono::duration<double>(wall_timeout_s));
    if (loop_.is_virtual()) {
      advance_to(now_ns() + to_ns(budget_s), 0);
      if (result.wait_until(deadline) != std::future_status::ready) return std::nullopt;
    } else {
      while (result.wait_for(std::chrono::milliseconds(1)) != std::future_status::ready) {
        refresh();
        if (std::chrono::steady_clock::now() > deadline) return std::nullopt;
      }
    }
    refresh();
    return result.get();
  }

  const ControllerStatus& status() {  // the newest the RT side published
    refresh();
    return status_;
  }
  // R1's tool pose (R1 base frame) at `stamp_ns` on the loop's clock, from the RT side's
  // pose history: interpolated between the two arm samples around it, or the newest when
  // `stamp_ns` is at most kPoseHoldNs past it (a frame exposed since the last sample).
  // nullopt otherwise, and `why` says how far outside the history the stamp is: a camera
  // stamping on another clock than the loop's shows up here.
  static constexpr std::int64_t kPoseHoldNs = 20'000'000;
  std::optional<Eigen::Isometry3d> r1_tcp_at(std::int64_t stamp_ns, std::string& why) const;
  std::int64_t now_ns() const noexcept { return loop_.clock().now_ns(); }
  // Seconds of loop time since this link was made (the session's clock for records).
  double now_s() const noexcept { return static_cast<double>(now_ns() - start_ns_) * 1e-9; }
  rt::RtLoopThread& loop() noexcept { return loop_; }

 private:
  MoveStatus r2_request(const Eigen::Isometry3d& goal, double tolerance_m, double stop_force_n, double speed_mps,
                        double timeout_s);
  static std::int64_t to_ns(double s) { return static_cast<std::int64_t>(s * 1e9); }
  void refresh() { (void)cycle_.status().read_from_non_rt(status_); }
  void send() { cycle_.commands().write_from_non_rt(command_); }
  void advance_to(std::int64_t until_ns, std::uint32_t stop_events);
  // Waits until `done(status)` holds; false on timeout.
  template <typename Done>
  bool wait_for(Done done, double timeout_s, std::uint32_t stop_events) {
    const std::int64_t deadline = now_ns() + to_ns(timeout_s);
    for (;;) {
      refresh();
      if (done(status_)) return true;
      if (now_ns() >= deadline) return false;
      if (loop_.is_virtual()) advance_to(deadline, stop_events);
      else std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }

  rt::RtLoopThread& loop_;
  ControllerCycle& cycle_;
  ControllerCommand command_;
  ControllerStatus status_;
  std::uint64_t sequence_ = 0;
  std::int64_t start_ns_ = 0;
};

}  // namespace platehand::fsm::executor
