// libFuzzer: python-can udp_multicast datagrams (msgpack). A decoded frame re-encodes
// and decodes to the same frame.
#include <cstddef>
#include <cstdint>

#include "drivers/can/udp_multicast_protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers::can;
  static udp_wire::Decoder decoder;
  CanFrame f;
  double t = 0;
  if (decoder.decode(std::span<const char>(reinterpret_cast<const char*>(data), size), f, t) != udp_wire::DecodeStatus::kOk)
    return 0;
  if (!is_valid(f)) __builtin_trap();
  char buf[udp_wire::kMaxDatagramBytes];
  const std::size_t n = udp_wire::encode(f, t, buf);
  CanFrame g;
  double t2 = 0;
  if (n == 0 || decoder.decode(std::span<const char>(buf, n), g, t2) != udp_wire::DecodeStatus::kOk) __builtin_trap();
  if (g.id != f.id || g.dlc != f.dlc || g.extended != f.extended || g.remote != f.remote) __builtin_trap();
  return 0;
}
