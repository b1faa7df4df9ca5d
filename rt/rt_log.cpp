#include "rt/rt_log.hpp"

#include <chrono>
#include <sstream>

namespace platehand::rt {

const char* to_string(LogLevel level) noexcept {
  switch (level) {
    case LogLevel::kDebug: return "debug";
    case LogLevel::kInfo: return "info";
    case LogLevel::kWarn: return "warn";
    case LogLevel::kError: return "error";
  }
  return "?";
}

std::string RtLog::format(const RtLogEntry& e) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(6);
  out << "[rt " << static_cast<double>(e.stamp_ns) * 1e-9 << "s " << to_string(e.level) << "] " << e.message;
  out.precision(6);
  out.unsetf(std::ios::fixed);
  for (int i = 0; i < e.arg_count && i < 4; ++i) out << (i == 0 ? " " : ", ") << e.args[i];
  return out.str();
}

RtLogDrain::RtLogDrain(RtLog& log, Sink sink, LogLevel min_level)
    : log_(log), sink_(std::move(sink)), min_level_(min_level) {
  thread_ = std::thread([this] {
    while (running_.load(std::memory_order_acquire)) {
      drain_once();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    drain_once();
  });
}

RtLogDrain::~RtLogDrain() { stop(); }

void RtLogDrain::stop() {
  running_.store(false, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

void RtLogDrain::drain_once() {
  RtLogEntry e;
  while (log_.try_pop(e)) {
    if (e.level >= min_level_) sink_(e);
  }
}

}  // namespace platehand::rt
