#include "drivers/sim/device_ends/onrobot_device.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>

#include <modbus/modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace platehand::drivers::sim {

namespace {
constexpr int kRegisterCount = 0x0110;  // 0 .. 271 for the 2FG7's, 0 .. 275 for the RG2's
int register_count(onrobot::Model m) { return m == onrobot::Model::kRg2 ? onrobot::rg2::kWidthWithOffset + 1 : kRegisterCount; }
}  // namespace

std::int64_t SimOnRobotComputeBox::now_ms() noexcept {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

SimOnRobotComputeBox::SimOnRobotComputeBox(SimCell& cell, const SimOnRobotParams& params) : cell_(cell), params_(params) {
  ctx_ = modbus_new_tcp(params_.bind_address.c_str(), params_.port);
  if (ctx_ == nullptr) throw std::runtime_error(std::string("simulated Compute Box: ") + modbus_strerror(errno));
  map_ = modbus_mapping_new_start_address(0, 0, 0, 0, 0, static_cast<unsigned>(register_count(params_.model)), 0, 0);
  listen_fd_ = modbus_tcp_listen(ctx_, 1);
  if (listen_fd_ < 0 || map_ == nullptr) {
    const std::string why = modbus_strerror(errno);
    if (map_ != nullptr) modbus_mapping_free(map_);
    modbus_free(ctx_);
    throw std::runtime_error("simulated Compute Box: listen on " + params_.bind_address + ":" + std::to_string(params_.port) +
                             ": " + why);
  }
  sockaddr_in a{};
  socklen_t len = sizeof a;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
  bound_port_ = ntohs(a.sin_port);
  onrobot::DeviceStatus s;
  s.width_m = params_.fingers == OnRobotFingers::kR1ToolGripper ? SimCell::kToolBlockWidthM : cell_.gripper_true_width_m();
  write_status(s);
  server_ = std::thread([this] { serve(); });
}

SimOnRobotComputeBox::~SimOnRobotComputeBox() {
  stop_ = true;
  if (server_.joinable()) server_.join();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  modbus_close(ctx_);
  modbus_mapping_free(map_);
  modbus_free(ctx_);
}

void SimOnRobotComputeBox::serve() {
  std::uint8_t query[MODBUS_TCP_MAX_ADU_LENGTH];
  while (!stop_) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    int listen = listen_fd_;
    const int client = modbus_tcp_accept(ctx_, &listen);
    if (client < 0) continue;
    modbus_set_indication_timeout(ctx_, 0, 50'000);  // wake up to see stop_
    while (!stop_) {
      if (drop_.exchange(false)) break;
      const int n = modbus_receive(ctx_, query);
      if (n < 0) {
        if (errno == ETIMEDOUT) continue;
        break;  // the client closed or sent garbage: wait for the next one
      }
      if (n == 0) continue;  // not for us
      requests_.fetch_add(1);
      while (now_ms() < stall_until_ms_.load() && !stop_) std::this_thread::sleep_for(std::chrono::milliseconds(2));
      const int header = modbus_get_header_length(ctx_);
      const std::uint8_t function = query[header];
      const std::lock_guard<std::mutex> lock(mutex_);
      if (modbus_reply(ctx_, query, n, map_) < 0) break;
      if (function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS || function == MODBUS_FC_WRITE_SINGLE_REGISTER) {
        hal::GripperCommand c;
        const int count = params_.model == onrobot::Model::kRg2 ? 3 : 4;
        if (onrobot::decode_command(params_.model, map_->tab_registers, count, c)) {
          pending_ = c;
          command_pending_ = true;
          commands_.fetch_add(1);
        }
      }
    }
    ::close(client);
  }
}

void SimOnRobotComputeBox::poll(std::int64_t now_ns) noexcept {
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  const bool tool = params_.fingers == OnRobotFingers::kR1ToolGripper;
  if (lock.owns_lock() && command_pending_) {
    if (tool) cell_.latch_tool_gripper_command(pending_);
    else cell_.latch_gripper_command(pending_);
    command_pending_ = false;
  }
  hal::GripperState g;
  if (tool) {
    cell_.advance_tool_gripper(now_ns);
    cell_.sample_tool_gripper(g);
  } else {
    cell_.advance_gripper(now_ns);
    cell_.sample_gripper(g);
  }
  if (!lock.owns_lock()) return;  // the server is answering: refresh next time
  onrobot::DeviceStatus s;
  s.width_m = g.width_m;
  s.force_n = g.grip_detected ? g.force_n : 0.0;
  s.busy = g.busy;
  s.grip_detected = g.grip_detected;
  s.safety_bits = safety_bits_.load();
  write_status(s);
}

void SimOnRobotComputeBox::write_status(onrobot::DeviceStatus s) noexcept {
  // The stroke a 2FG7 reports: 1..73 mm external (assumed from the datasheet's class).
  s.min_width_m = 0.001;
  s.max_width_m = params_.model == onrobot::Model::kRg2 ? onrobot::rg2::kMaxWidthM : 0.073;
  const onrobot::RegisterBlock b = onrobot::encode_status(params_.model, s);
  for (int i = 0; i < onrobot::status_block_count(params_.model); ++i)
    map_->tab_registers[onrobot::status_block_start(params_.model) + i] = b[static_cast<std::size_t>(i)];
}

}  // namespace platehand::drivers::sim
