// libFuzzer: candump -l log lines. A parsed line formats back to a line that parses to
// the same frame.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "drivers/can/candump_log.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers::can;
  candump::LogLine l;
  if (candump::parse_line(std::string_view(reinterpret_cast<const char*>(data), size), l) != candump::ParseStatus::kOk)
    return 0;
  if (!is_valid(l.frame)) __builtin_trap();
  char buf[candump::kMaxLineBytes];
  const std::size_t n = candump::format_line(l.frame, l.interface_name, l.frame.stamp_ns, buf);
  if (n == 0) return 0;  // an interface name the writer refuses (too long)
  candump::LogLine again;
  if (candump::parse_line(std::string_view(buf, n), again) != candump::ParseStatus::kOk) __builtin_trap();
  if (again.frame.id != l.frame.id || again.frame.dlc != l.frame.dlc || again.frame.data != l.frame.data ||
      again.frame.remote != l.frame.remote || again.frame.error != l.frame.error)
    __builtin_trap();
  return 0;
}
