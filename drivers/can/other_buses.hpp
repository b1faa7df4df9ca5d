#pragma once
// The buses without a socket of their own: a candump-log replay, an in-process cable,
// and a recorder that wraps any bus.
#include <atomic>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "drivers/can/can_bus.hpp"
#include "drivers/can/candump_log.hpp"
#include "drivers/can/id_filter.hpp"
#include "rt/spsc_ring.hpp"

namespace platehand::drivers::can {

// log:FILE[:fast]. The file is read and checked at open (a bad line is an error naming
// the file and line); receive() then hands out the frames at their recorded pace from
// the first receive(), or all at once with `fast`. Sent frames go nowhere (counted).
class LogReplayBus final : public CanBus {
 public:
  LogReplayBus(const std::string& path, bool as_fast_as_read, const std::string& spec);
  void set_receive_filter(std::span<const std::uint32_t> ids) override;
  [[nodiscard]] SendStatus send(const CanFrame& frame) noexcept override;
  [[nodiscard]] std::size_t receive(std::span<CanFrame> out) noexcept override;
  void wait_readable(std::int64_t timeout_ns) override;
  BusState state() const noexcept override { return BusState::kActive; }
  const BusCounters& counters() const noexcept override { return counters_; }
  const std::string& spec() const noexcept override { return spec_; }
  const std::string& channel() const noexcept override { return channel_; }
  bool finished() const noexcept override { return next_ >= frames_.size(); }
  std::size_t frame_count() const noexcept { return frames_.size(); }

 private:
  std::int64_t due_offset_ns(std::size_t index) const noexcept;
  std::string spec_;
  std::string channel_;
  bool fast_;
  std::vector<CanFrame> frames_;
  IdFilter filter_;
  std::size_t next_ = 0;
  std::int64_t start_monotonic_ns_ = -1;
  BusCounters counters_;
};

// mem:NAME: a cable with two ends inside one process. Each direction is an SPSC ring,
// so one thread may drive each end. A third open of the same name is an error.
class MemoryBus final : public CanBus {
 public:
  struct Cable;
  MemoryBus(std::shared_ptr<Cable> cable, int end, const std::string& spec);
  ~MemoryBus() override;
  void set_receive_filter(std::span<const std::uint32_t> ids) override;
  [[nodiscard]] SendStatus send(const CanFrame& frame) noexcept override;
  [[nodiscard]] std::size_t receive(std::span<CanFrame> out) noexcept override;
  void wait_readable(std::int64_t timeout_ns) override;
  BusState state() const noexcept override;
  const BusCounters& counters() const noexcept override { return counters_; }
  const std::string& spec() const noexcept override { return spec_; }
  const std::string& channel() const noexcept override { return spec_; }
  // Test hook: puts the cable into bus-off (both ends report it) or back to active.
  void inject_bus_state(BusState state) noexcept;

 private:
  std::shared_ptr<Cable> cable_;
  int end_;
  std::string spec_;
  IdFilter filter_;
  BusCounters counters_;
};
std::unique_ptr<MemoryBus> open_memory_bus(const std::string& name, const std::string& spec);

// Wraps a bus and appends every frame it sends or receives to a candump -l file. The
// RT side only pushes into a ring; a writer thread formats and writes.
class RecordingBus final : public CanBus {
 public:
  RecordingBus(std::unique_ptr<CanBus> inner, const std::string& path);
  ~RecordingBus() override;
  void set_receive_filter(std::span<const std::uint32_t> ids) override { inner_->set_receive_filter(ids); }
  [[nodiscard]] SendStatus send(const CanFrame& frame) noexcept override;
  [[nodiscard]] std::size_t receive(std::span<CanFrame> out) noexcept override;
  void wait_readable(std::int64_t timeout_ns) override { inner_->wait_readable(timeout_ns); }
  BusState state() const noexcept override { return inner_->state(); }
  const BusCounters& counters() const noexcept override;
  const std::string& spec() const noexcept override { return inner_->spec(); }
  const std::string& channel() const noexcept override { return inner_->channel(); }
  bool finished() const noexcept override { return inner_->finished(); }

 private:
  void record(const CanFrame& frame) noexcept;
  void writer_loop();
  std::unique_ptr<CanBus> inner_;
  std::string log_channel_;
  std::FILE* file_ = nullptr;
  rt::SpscRing<CanFrame, 8192> ring_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> drops_{0};
  mutable BusCounters merged_;
  std::thread writer_;
};

}  // namespace platehand::drivers::can
