#include "drivers/can/candump_log.hpp"

#include <cstring>

namespace platehand::drivers::can::candump {

const char* to_string(ParseStatus status) noexcept {
  switch (status) {
    case ParseStatus::kOk: return "ok";
    case ParseStatus::kEmpty: return "empty";
    case ParseStatus::kBadTimestamp: return "bad_timestamp";
    case ParseStatus::kBadInterface: return "bad_interface";
    case ParseStatus::kBadId: return "bad_id";
    case ParseStatus::kBadData: return "bad_data";
    case ParseStatus::kFdFrame: return "fd_frame";
    case ParseStatus::kTrailing: return "trailing";
  }
  return "?";
}

namespace {

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool parse_decimal(std::string_view s, std::int64_t& out, int max_digits) noexcept {
  if (s.empty() || static_cast<int>(s.size()) > max_digits) return false;
  std::int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  out = v;
  return true;
}

bool is_space(char c) noexcept { return c == ' ' || c == '\t'; }

}  // namespace

ParseStatus parse_line(std::string_view line, LogLine& out) noexcept {
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r' || is_space(line.back()))) line.remove_suffix(1);
  while (!line.empty() && is_space(line.front())) line.remove_prefix(1);
  if (line.empty() || line.front() == '#') return ParseStatus::kEmpty;
  out = LogLine{};
  // (SECONDS.FRACTION)
  if (line.front() != '(') return ParseStatus::kBadTimestamp;
  const std::size_t close = line.find(')');
  if (close == std::string_view::npos) return ParseStatus::kBadTimestamp;
  const std::string_view stamp = line.substr(1, close - 1);
  const std::size_t dot = stamp.find('.');
  std::int64_t seconds = 0, fraction = 0;
  if (dot == std::string_view::npos || !parse_decimal(stamp.substr(0, dot), seconds, 12)) return ParseStatus::kBadTimestamp;
  const std::string_view frac = stamp.substr(dot + 1);
  if (!parse_decimal(frac, fraction, 9)) return ParseStatus::kBadTimestamp;
  std::int64_t scale = 1;
  for (std::size_t i = frac.size(); i < 9; ++i) scale *= 10;
  out.frame.stamp_ns = seconds * 1'000'000'000 + fraction * scale;
  line.remove_prefix(close + 1);
  if (line.empty() || !is_space(line.front())) return ParseStatus::kBadInterface;
  while (!line.empty() && is_space(line.front())) line.remove_prefix(1);
  // IFACE
  std::size_t end = 0;
  while (end < line.size() && !is_space(line[end])) ++end;
  if (end == 0 || end >= 16) return ParseStatus::kBadInterface;
  out.interface_name = line.substr(0, end);
  line.remove_prefix(end);
  while (!line.empty() && is_space(line.front())) line.remove_prefix(1);
  // ID#DATA
  end = 0;
  while (end < line.size() && !is_space(line[end])) ++end;
  std::string_view frame = line.substr(0, end);
  line.remove_prefix(end);
  const std::size_t hash = frame.find('#');
  if (hash == std::string_view::npos) return ParseStatus::kBadId;
  const std::string_view id_text = frame.substr(0, hash);
  if (id_text.size() != 3 && id_text.size() != 8) return ParseStatus::kBadId;
  std::uint32_t id = 0;
  for (char c : id_text) {
    const int v = hex_value(c);
    if (v < 0) return ParseStatus::kBadId;
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  CanFrame& f = out.frame;
  if (id_text.size() == 3) {
    if (id > kStandardIdMask) return ParseStatus::kBadId;
  } else if (id & kErrorFlag) {
    f.error = true;
    id &= kExtendedIdMask;
  } else {
    if (id > kExtendedIdMask) return ParseStatus::kBadId;
    f.extended = true;
  }
  f.id = id;
  std::string_view data = frame.substr(hash + 1);
  if (!data.empty() && data.front() == '#') return ParseStatus::kFdFrame;
  if (!data.empty() && (data.front() == 'R' || data.front() == 'r')) {
    if (f.error) return ParseStatus::kBadData;
    f.remote = true;
    data.remove_prefix(1);
    if (data.size() > 1) return ParseStatus::kBadData;
    if (data.size() == 1) {
      const int v = hex_value(data.front());
      if (v < 0 || v > kMaxDlc) return ParseStatus::kBadData;
      f.dlc = static_cast<std::uint8_t>(v);
    }
  } else {
    if (data.size() % 2 != 0 || data.size() > 2u * kMaxDlc) return ParseStatus::kBadData;
    for (std::size_t i = 0; i < data.size(); i += 2) {
      const int hi = hex_value(data[i]), lo = hex_value(data[i + 1]);
      if (hi < 0 || lo < 0) return ParseStatus::kBadData;
      f.data[i / 2] = static_cast<std::uint8_t>(hi << 4 | lo);
    }
    f.dlc = static_cast<std::uint8_t>(data.size() / 2);
  }
  while (!line.empty() && is_space(line.front())) line.remove_prefix(1);
  if (line.size() == 1 && (line.front() == 'T' || line.front() == 'R')) {
    out.direction = line.front();
    line.remove_prefix(1);
  }
  if (!line.empty()) return ParseStatus::kTrailing;
  return ParseStatus::kOk;
}

std::size_t format_line(const CanFrame& f, std::string_view interface_name, std::int64_t stamp_ns,
                        std::span<char> out) noexcept {
  static constexpr char kHex[] = "0123456789ABCDEF";
  char buf[kMaxLineBytes];
  std::size_t n = 0;
  auto put = [&](char c) {
    if (n < sizeof(buf)) buf[n] = c;
    ++n;
  };
  auto put_decimal = [&](std::int64_t v, int width) {
    char digits[20];
    int count = 0;
    do {
      digits[count++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v > 0 && count < 20);
    for (int i = count; i < width; ++i) put('0');
    while (count > 0) put(digits[--count]);
  };
  if (stamp_ns < 0) stamp_ns = 0;
  put('(');
  put_decimal(stamp_ns / 1'000'000'000, 10);
  put('.');
  put_decimal((stamp_ns % 1'000'000'000) / 1000, 6);
  put(')');
  put(' ');
  if (interface_name.empty() || interface_name.size() >= 16) return 0;
  for (char c : interface_name) put(c);
  put(' ');
  const bool long_id = f.extended || f.error;
  const std::uint32_t id = f.error ? (f.id | kErrorFlag) : f.id;
  for (int shift = long_id ? 28 : 8; shift >= 0; shift -= 4) put(kHex[(id >> shift) & 0xF]);
  put('#');
  if (f.remote) {
    put('R');
    if (f.dlc > 0) put(kHex[f.dlc & 0xF]);
  } else {
    for (std::uint8_t i = 0; i < f.dlc && i < kMaxDlc; ++i) {
      put(kHex[f.data[i] >> 4]);
      put(kHex[f.data[i] & 0xF]);
    }
  }
  put('\n');
  if (n > sizeof(buf) || n > out.size()) return 0;
  std::memcpy(out.data(), buf, n);
  return n;
}

}  // namespace platehand::drivers::can::candump
