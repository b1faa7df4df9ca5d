#include "drivers/can/other_buses.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>
#include <time.h>

namespace platehand::drivers::can {

namespace {

std::int64_t clock_ns(clockid_t id) noexcept {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

// ---------------------------------------------------------------- log replay

LogReplayBus::LogReplayBus(const std::string& path, bool as_fast_as_read, const std::string& spec)
    : spec_(spec), channel_("log"), fast_(as_fast_as_read) {
  std::ifstream in(path);
  if (!in) throw BusError(spec + ": cannot open the log file '" + path + "': " + std::strerror(errno));
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    candump::LogLine parsed;
    const candump::ParseStatus s = candump::parse_line(line, parsed);
    if (s == candump::ParseStatus::kEmpty) continue;
    if (s != candump::ParseStatus::kOk)
      throw BusError(path + ":" + std::to_string(number) + ": not a candump -l line (" + candump::to_string(s) +
                     "): '" + line.substr(0, 80) + "'");
    if (frames_.empty()) channel_ = std::string(parsed.interface_name);
    frames_.push_back(parsed.frame);
  }
  if (in.bad()) throw BusError(spec + ": reading '" + path + "' failed");
}

void LogReplayBus::set_receive_filter(std::span<const std::uint32_t> ids) {
  filter_.assign(ids);
}

SendStatus LogReplayBus::send(const CanFrame& frame) noexcept {
  if (!is_valid(frame)) return SendStatus::kInvalidFrame;
  ++counters_.tx_frames;
  return SendStatus::kOk;
}

std::int64_t LogReplayBus::due_offset_ns(std::size_t index) const noexcept {
  return frames_[index].stamp_ns - frames_.front().stamp_ns;
}

std::size_t LogReplayBus::receive(std::span<CanFrame> out) noexcept {
  if (start_monotonic_ns_ < 0) start_monotonic_ns_ = clock_ns(CLOCK_MONOTONIC);
  const std::int64_t elapsed = clock_ns(CLOCK_MONOTONIC) - start_monotonic_ns_;
  std::size_t count = 0;
  while (count < out.size() && next_ < frames_.size()) {
    if (!fast_ && due_offset_ns(next_) > elapsed) break;
    const CanFrame& f = frames_[next_++];
    if (!filter_.passes(f)) continue;
    out[count++] = f;
    ++counters_.rx_frames;
    if (f.error) ++counters_.error_frames;
  }
  return count;
}

void LogReplayBus::wait_readable(std::int64_t timeout_ns) {
  if (next_ >= frames_.size() || fast_ || start_monotonic_ns_ < 0) return;
  const std::int64_t wait = due_offset_ns(next_) - (clock_ns(CLOCK_MONOTONIC) - start_monotonic_ns_);
  if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(std::min(wait, timeout_ns)));
}

// ---------------------------------------------------------------- in-process cable

struct MemoryBus::Cable {
  rt::SpscRing<CanFrame, 4096> to_end[2];
  std::atomic<int> ends_open{0};
  std::atomic<BusState> state{BusState::kActive};
};

namespace {
std::mutex registry_mutex;  // open/close only: non-RT
std::map<std::string, std::weak_ptr<MemoryBus::Cable>> registry;
}  // namespace

std::unique_ptr<MemoryBus> open_memory_bus(const std::string& name, const std::string& spec) {
  if (name.empty()) throw BusError(spec + ": mem: needs a name, e.g. mem:r1");
  std::lock_guard<std::mutex> lock(registry_mutex);
  std::shared_ptr<MemoryBus::Cable> cable = registry[name].lock();
  if (!cable) {
    cable = std::make_shared<MemoryBus::Cable>();
    registry[name] = cable;
  }
  const int end = cable->ends_open.fetch_add(1);
  if (end >= 2) {
    cable->ends_open.fetch_sub(1);
    throw BusError(spec + ": the in-process cable already has two ends open");
  }
  return std::make_unique<MemoryBus>(cable, end, spec);
}

MemoryBus::MemoryBus(std::shared_ptr<Cable> cable, int end, const std::string& spec)
    : cable_(std::move(cable)), end_(end), spec_(spec) {}

MemoryBus::~MemoryBus() {
  std::lock_guard<std::mutex> lock(registry_mutex);
  cable_->ends_open.fetch_sub(1);
}

void MemoryBus::set_receive_filter(std::span<const std::uint32_t> ids) {
  filter_.assign(ids);
}

BusState MemoryBus::state() const noexcept { return cable_->state.load(std::memory_order_acquire); }

void MemoryBus::inject_bus_state(BusState s) noexcept {
  if (s == BusState::kBusOff) ++counters_.bus_off;
  cable_->state.store(s, std::memory_order_release);
}

SendStatus MemoryBus::send(const CanFrame& frame) noexcept {
  if (!is_valid(frame) || frame.error) return SendStatus::kInvalidFrame;
  if (state() == BusState::kBusOff) {
    ++counters_.tx_errors;
    return SendStatus::kBusOff;
  }
  CanFrame f = frame;
  f.stamp_ns = clock_ns(CLOCK_REALTIME);
  f.source_stamp_ns = f.stamp_ns;  // in-process: sent and received on one clock
  if (!cable_->to_end[1 - end_].try_push(f)) {
    ++counters_.tx_queue_full;
    return SendStatus::kQueueFull;
  }
  ++counters_.tx_frames;
  return SendStatus::kOk;
}

std::size_t MemoryBus::receive(std::span<CanFrame> out) noexcept {
  std::size_t count = 0;
  CanFrame f;
  while (count < out.size() && cable_->to_end[end_].try_pop(f)) {
    if (!filter_.passes(f)) continue;
    out[count++] = f;
    ++counters_.rx_frames;
  }
  return count;
}

void MemoryBus::wait_readable(std::int64_t timeout_ns) {
  const std::int64_t until = clock_ns(CLOCK_MONOTONIC) + timeout_ns;
  while (cable_->to_end[end_].size() == 0 && clock_ns(CLOCK_MONOTONIC) < until)
    std::this_thread::sleep_for(std::chrono::microseconds(200));
}

// ---------------------------------------------------------------- recorder

RecordingBus::RecordingBus(std::unique_ptr<CanBus> inner, const std::string& path) : inner_(std::move(inner)) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr)
    throw BusError(inner_->spec() + ": cannot write the record file '" + path + "': " + std::strerror(errno));
  // canplayer maps interfaces by name; a name with ':' or '/' would not survive its parser.
  log_channel_ = inner_->channel();
  for (char& c : log_channel_)
    if (c == ':' || c == '/' || c == ' ' || c == '[' || c == ']' || c == '@') c = '_';
  if (log_channel_.size() > 15) log_channel_.resize(15);
  writer_ = std::thread([this] { writer_loop(); });
}

RecordingBus::~RecordingBus() {
  stop_.store(true, std::memory_order_release);
  if (writer_.joinable()) writer_.join();
  if (file_ != nullptr) std::fclose(file_);
}

void RecordingBus::record(const CanFrame& frame) noexcept {
  CanFrame f = frame;
  if (f.stamp_ns == 0) f.stamp_ns = clock_ns(CLOCK_REALTIME);
  if (!ring_.try_push(f)) drops_.fetch_add(1, std::memory_order_relaxed);
}

SendStatus RecordingBus::send(const CanFrame& frame) noexcept {
  const SendStatus s = inner_->send(frame);
  if (s == SendStatus::kOk) {
    CanFrame f = frame;
    f.stamp_ns = 0;
    record(f);
  }
  return s;
}

std::size_t RecordingBus::receive(std::span<CanFrame> out) noexcept {
  const std::size_t n = inner_->receive(out);
  for (std::size_t i = 0; i < n; ++i) record(out[i]);
  return n;
}

const BusCounters& RecordingBus::counters() const noexcept {
  merged_ = inner_->counters();
  merged_.record_drops = drops_.load(std::memory_order_relaxed);
  return merged_;
}

void RecordingBus::writer_loop() {
  char line[candump::kMaxLineBytes];
  for (;;) {
    CanFrame f;
    bool wrote = false;
    while (ring_.try_pop(f)) {
      const std::size_t n = candump::format_line(f, log_channel_, f.stamp_ns, line);
      if (n > 0) std::fwrite(line, 1, n, file_);
      wrote = true;
    }
    if (wrote) std::fflush(file_);
    if (stop_.load(std::memory_order_acquire) && ring_.size() == 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// ---------------------------------------------------------------- spec

}  // namespace platehand::drivers::can
