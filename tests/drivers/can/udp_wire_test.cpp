#include "drivers/can/udp_multicast_protocol.hpp"

#include <gtest/gtest.h>

#include <msgpack.hpp>

namespace platehand::drivers::can::udp_wire {
namespace {

std::string pack(const std::function<void(msgpack::packer<msgpack::sbuffer>&)>& body) {
  msgpack::sbuffer b;
  msgpack::packer<msgpack::sbuffer> p(b);
  body(p);
  return std::string(b.data(), b.size());
}

// A map laid out as python-can 4.1's pack_message writes it, with one field replaceable.
std::string python_can_map(int skip = -1, const std::string& extra_key = "", bool fd = false, unsigned dlc = 3,
                           unsigned data_len = 3, std::uint64_t id = 0x123) {
  return pack([&](msgpack::packer<msgpack::sbuffer>& p) {
    p.pack_map(11 - (skip >= 0 ? 1 : 0) + (extra_key.empty() ? 0 : 1));
    auto key = [&](const char* k) { p.pack(std::string(k)); };
    int i = 0;
    auto field = [&](const char* k, auto&& value) {
      if (i++ == skip) return;
      key(k);
      value();
    };
    field("timestamp", [&] { p.pack(1.5); });
    field("arbitration_id", [&] { p.pack(id); });
    field("is_extended_id", [&] { p.pack(false); });
    field("is_remote_frame", [&] { p.pack(false); });
    field("is_error_frame", [&] { p.pack(false); });
    field("channel", [&] { p.pack_nil(); });
    field("dlc", [&] { p.pack(dlc); });
    field("data", [&] {
      const char bytes[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
      p.pack_bin(data_len);
      p.pack_bin_body(bytes, data_len);
    });
    field("is_fd", [&] { p.pack(fd); });
    field("bitrate_switch", [&] { p.pack(false); });
    field("error_state_indicator", [&] { p.pack(false); });
    if (!extra_key.empty()) {
      key(extra_key.c_str());
      p.pack(1);
    }
  });
}

TEST(UdpWire, DecodesPythonCanLayout) {
  Decoder d;
  CanFrame f;
  double t = 0;
  const std::string m = python_can_map();
  ASSERT_EQ(d.decode(std::span<const char>(m.data(), m.size()), f, t), DecodeStatus::kOk);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.dlc, 3);
  EXPECT_EQ(f.data[2], 3);
  EXPECT_DOUBLE_EQ(t, 1.5);
}

TEST(UdpWire, EncodeThenDecodeIsIdentity) {
  Decoder d;
  CanFrame in = make_frame(0x1FFFFFFF, {9, 8, 7, 6, 5, 4, 3, 2});
  in.extended = true;
  char buf[kMaxDatagramBytes];
  const std::size_t n = encode(in, 12.25, buf);
  ASSERT_GT(n, 0u);
  CanFrame out;
  double t = 0;
  ASSERT_EQ(d.decode(std::span<const char>(buf, n), out, t), DecodeStatus::kOk);
  EXPECT_EQ(out.id, in.id);
  EXPECT_TRUE(out.extended);
  EXPECT_EQ(out.data, in.data);
  EXPECT_DOUBLE_EQ(t, 12.25);
  char tiny[10];
  EXPECT_EQ(encode(in, 0, tiny), 0u);
}

TEST(UdpWire, RejectsBadDatagramsWithTheirReason) {
  Decoder d;
  CanFrame f;
  double t = 0;
  auto decode = [&](const std::string& s) { return d.decode(std::span<const char>(s.data(), s.size()), f, t); };
  EXPECT_EQ(decode(""), DecodeStatus::kNotMsgpack);
  EXPECT_EQ(decode(python_can_map().substr(0, 20)), DecodeStatus::kNotMsgpack);  // truncated
  EXPECT_EQ(decode(pack([](auto& p) { p.pack(42); })), DecodeStatus::kNotAMap);
  EXPECT_EQ(decode(pack([](auto& p) { p.pack_array(1); p.pack(1); })), DecodeStatus::kNotAMap);
  EXPECT_EQ(decode(python_can_map(-1, "surprise")), DecodeStatus::kUnknownKey);
  EXPECT_EQ(decode(python_can_map(1)), DecodeStatus::kMissingKey);  // no arbitration_id
  EXPECT_EQ(decode(python_can_map(-1, "", true)), DecodeStatus::kFdFrame);
  EXPECT_EQ(decode(python_can_map(-1, "", false, 9, 9)), DecodeStatus::kBadDlc);
  EXPECT_EQ(decode(python_can_map(-1, "", false, 4, 3)), DecodeStatus::kBadDlc);
  EXPECT_EQ(decode(python_can_map(-1, "", false, 3, 3, 0x800)), DecodeStatus::kBadId);
  EXPECT_EQ(decode(python_can_map() + "x"), DecodeStatus::kTrailingBytes);
  // A valid one still decodes after all that: the decoder keeps no stale state.
  EXPECT_EQ(decode(python_can_map()), DecodeStatus::kOk);
}

}  // namespace
}  // namespace platehand::drivers::can::udp_wire
