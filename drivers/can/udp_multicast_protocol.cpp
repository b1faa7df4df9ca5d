#include "drivers/can/udp_multicast_protocol.hpp"

#include <cstring>
#include <string_view>

#include <msgpack.hpp>

namespace platehand::drivers::can::udp_wire {

const char* to_string(DecodeStatus status) noexcept {
  switch (status) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kNotMsgpack: return "not_msgpack";
    case DecodeStatus::kNotAMap: return "not_a_map";
    case DecodeStatus::kUnknownKey: return "unknown_key";
    case DecodeStatus::kBadType: return "bad_type";
    case DecodeStatus::kMissingKey: return "missing_key";
    case DecodeStatus::kFdFrame: return "fd_frame";
    case DecodeStatus::kBadId: return "bad_id";
    case DecodeStatus::kBadDlc: return "bad_dlc";
    case DecodeStatus::kTrailingBytes: return "trailing_bytes";
  }
  return "?";
}

namespace {

// msgpack packer sink over a caller's fixed buffer: no allocation.
struct FixedSink {
  std::span<char> out;
  std::size_t used = 0;
  bool overflow = false;
  void write(const char* data, std::size_t n) {
    if (overflow || used + n > out.size()) {
      overflow = true;
      return;
    }
    std::memcpy(out.data() + used, data, n);
    used += n;
  }
};

enum Key : std::uint8_t {
  kTimestamp, kArbitrationId, kIsExtended, kIsRemote, kIsError, kChannel, kDlc, kData, kIsFd, kBrs, kEsi, kKeyCount
};
constexpr std::string_view kKeyNames[kKeyCount] = {
    "timestamp", "arbitration_id", "is_extended_id", "is_remote_frame", "is_error_frame", "channel",
    "dlc",       "data",           "is_fd",          "bitrate_switch",  "error_state_indicator"};

void pack_key(msgpack::packer<FixedSink>& p, Key k) {
  p.pack_str(static_cast<std::uint32_t>(kKeyNames[k].size()));
  p.pack_str_body(kKeyNames[k].data(), static_cast<std::uint32_t>(kKeyNames[k].size()));
}

}  // namespace

std::size_t encode(const CanFrame& f, double timestamp_s, std::span<char> out) noexcept {
  FixedSink sink{out};
  msgpack::packer<FixedSink> p(sink);
  p.pack_map(kKeyCount);
  pack_key(p, kTimestamp);
  p.pack_double(timestamp_s);
  pack_key(p, kArbitrationId);
  p.pack_uint32(f.id);
  pack_key(p, kIsExtended);
  p.pack(f.extended);
  pack_key(p, kIsRemote);
  p.pack(f.remote);
  pack_key(p, kIsError);
  p.pack(f.error);
  pack_key(p, kChannel);
  p.pack_nil();
  pack_key(p, kDlc);
  p.pack_uint8(f.dlc);
  pack_key(p, kData);
  const std::uint32_t n = f.remote ? 0u : f.dlc;  // python-can sends empty data for a remote frame
  p.pack_bin(n);
  p.pack_bin_body(reinterpret_cast<const char*>(f.data.data()), n);
  pack_key(p, kIsFd);
  p.pack_false();
  pack_key(p, kBrs);
  p.pack_false();
  pack_key(p, kEsi);
  p.pack_false();
  return sink.overflow ? 0 : sink.used;
}

// SAX visitor over one flat map. Any nesting, unknown key or wrong type stops the parse.
struct Decoder::Impl {
  struct Visitor : msgpack::null_visitor {
    int depth = 0;
    bool in_key = false;
    int key = -1;
    bool seen[kKeyCount] = {};
    DecodeStatus status = DecodeStatus::kOk;
    double timestamp = 0.0;
    std::uint64_t id = 0;
    bool flags[kKeyCount] = {};
    std::uint64_t dlc = 0;
    std::uint8_t data[8] = {};
    std::uint32_t data_len = 0;

    void init() {
      *this = Visitor{};
    }
    bool fail(DecodeStatus s) {
      if (status == DecodeStatus::kOk) status = s;
      return false;
    }
    bool value_ok() const { return depth == 1 && !in_key && key >= 0; }
    bool start_map(std::uint32_t) {
      if (depth != 0) return fail(DecodeStatus::kBadType);
      ++depth;
      return true;
    }
    bool end_map() {
      --depth;
      return true;
    }
    bool start_array(std::uint32_t) { return fail(depth == 0 ? DecodeStatus::kNotAMap : DecodeStatus::kBadType); }
    bool start_map_key() {
      in_key = true;
      key = -1;
      return true;
    }
    bool end_map_key() {
      in_key = false;
      return key >= 0;
    }
    bool visit_str(const char* v, std::uint32_t size) {
      if (depth == 0) return fail(DecodeStatus::kNotAMap);
      if (in_key) {
        const std::string_view s(v, size);
        for (int k = 0; k < kKeyCount; ++k)
          if (s == kKeyNames[k]) {
            if (seen[k]) return fail(DecodeStatus::kBadType);  // a repeated key
            key = k;
            seen[k] = true;
            return true;
          }
        return fail(DecodeStatus::kUnknownKey);
      }
      if (value_ok() && key == kChannel) return true;  // a channel name is informative only
      return fail(DecodeStatus::kBadType);
    }
    bool visit_boolean(bool v) {
      if (depth == 0) return fail(DecodeStatus::kNotAMap);
      if (!value_ok()) return fail(DecodeStatus::kBadType);
      switch (key) {
        case kIsExtended: case kIsRemote: case kIsError: case kIsFd: case kBrs: case kEsi:
          flags[key] = v;
          return true;
        default: return fail(DecodeStatus::kBadType);
      }
    }
    bool visit_nil() {
      if (depth == 0) return fail(DecodeStatus::kNotAMap);
      if (value_ok() && key == kChannel) return true;
      return fail(DecodeStatus::kBadType);
    }
    bool visit_positive_integer(std::uint64_t v) {
      if (depth == 0) return fail(DecodeStatus::kNotAMap);
      if (!value_ok()) return fail(DecodeStatus::kBadType);
      switch (key) {
        case kArbitrationId: id = v; return true;
        case kDlc: dlc = v; return true;
        case kTimestamp: timestamp = static_cast<double>(v); return true;
        case kChannel: return true;
        default: return fail(DecodeStatus::kBadType);
      }
    }
    bool visit_negative_integer(std::int64_t v) {
      if (value_ok() && key == kTimestamp) {
        timestamp = static_cast<double>(v);
        return true;
      }
      if (value_ok() && key == kChannel) return true;
      if (value_ok() && (key == kArbitrationId)) return fail(DecodeStatus::kBadId);
      if (value_ok() && (key == kDlc)) return fail(DecodeStatus::kBadDlc);
      return fail(depth == 0 ? DecodeStatus::kNotAMap : DecodeStatus::kBadType);
    }
    bool visit_float32(float v) { return visit_float64(static_cast<double>(v)); }
    bool visit_float64(double v) {
      if (value_ok() && key == kTimestamp) {
        timestamp = v;
        return true;
      }
      return fail(depth == 0 ? DecodeStatus::kNotAMap : DecodeStatus::kBadType);
    }
    bool visit_bin(const char* v, std::uint32_t size) {
      if (!value_ok() || key != kData) return fail(depth == 0 ? DecodeStatus::kNotAMap : DecodeStatus::kBadType);
      if (size > 8) return fail(DecodeStatus::kBadDlc);
      std::memcpy(data, v, size);
      data_len = size;
      return true;
    }
    bool visit_ext(const char*, std::uint32_t) { return fail(depth == 0 ? DecodeStatus::kNotAMap : DecodeStatus::kBadType); }
    void parse_error(std::size_t, std::size_t) { fail(DecodeStatus::kNotMsgpack); }
    void insufficient_bytes(std::size_t, std::size_t) { fail(DecodeStatus::kNotMsgpack); }
  };
  Visitor visitor;
  msgpack::v2::detail::parse_helper<Visitor> helper{visitor};
};

Decoder::Decoder() : impl_(std::make_unique<Impl>()) {
  // Prime the parse stack once (its first push reserves), so decode() never allocates.
  char buf[kMaxDatagramBytes];
  const std::size_t n = encode(CanFrame{}, 0.0, buf);
  CanFrame f;
  double t = 0.0;
  (void)decode(std::span<const char>(buf, n), f, t);
}

Decoder::~Decoder() = default;

DecodeStatus Decoder::decode(std::span<const char> datagram, CanFrame& frame, double& timestamp_s) noexcept {
  Impl::Visitor& v = impl_->visitor;
  impl_->helper.init();
  if (datagram.empty()) return DecodeStatus::kNotMsgpack;
  std::size_t off = 0;
  msgpack::parse_return r;
  try {
    r = impl_->helper.execute(datagram.data(), datagram.size(), off);
  } catch (...) {  // msgpack reports size overflows by throwing; a datagram is small
    return DecodeStatus::kNotMsgpack;
  }
  if (v.status != DecodeStatus::kOk) return v.status;
  if (r == msgpack::PARSE_CONTINUE) return DecodeStatus::kNotMsgpack;
  if (r != msgpack::PARSE_SUCCESS) return DecodeStatus::kNotMsgpack;
  if (off != datagram.size()) return DecodeStatus::kTrailingBytes;
  for (int k = 0; k < kKeyCount; ++k)
    if (!v.seen[k] && k != kChannel && k != kBrs && k != kEsi) return DecodeStatus::kMissingKey;
  if (v.flags[kIsFd]) return DecodeStatus::kFdFrame;
  const bool extended = v.flags[kIsExtended];
  const bool error = v.flags[kIsError];
  if (v.id > (extended || error ? kExtendedIdMask : kStandardIdMask)) return DecodeStatus::kBadId;
  if (v.dlc > kMaxDlc) return DecodeStatus::kBadDlc;
  const bool remote = v.flags[kIsRemote];
  if (!remote && v.data_len != v.dlc) return DecodeStatus::kBadDlc;
  frame = CanFrame{};
  frame.id = static_cast<std::uint32_t>(v.id);
  frame.extended = extended;
  frame.remote = remote;
  frame.error = error;
  frame.dlc = static_cast<std::uint8_t>(v.dlc);
  std::memcpy(frame.data.data(), v.data, v.data_len);
  timestamp_s = v.timestamp;
  return DecodeStatus::kOk;
}

}  // namespace platehand::drivers::can::udp_wire
