// libFuzzer: every CANopen decoder on one arbitrary frame (NMT, heartbeat, EMCY, SDO
// request and response, a PDO under a mapping also taken from the input).
#include <cstddef>
#include <cstdint>

#include "drivers/canopen_gripper/canopen_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers;
  if (size < 11) return 0;
  can::CanFrame f;
  f.id = static_cast<std::uint32_t>(data[0] | (data[1] << 8)) & 0x7FF;
  f.dlc = data[2] % 10;
  for (int b = 0; b < 8; ++b) f.data[static_cast<std::size_t>(b)] = data[3 + b];
  const std::uint8_t node = static_cast<std::uint8_t>((f.id & 0x7F) == 0 ? 1 : f.id & 0x7F);
  canopen::NmtRequest nmt;
  (void)canopen::decode_nmt(f, nmt);
  std::uint8_t state = 0;
  (void)canopen::decode_heartbeat(f, node, state);
  canopen::Emcy emcy;
  (void)canopen::decode_emcy(f, node, emcy);
  canopen::SdoRequest q;
  if (canopen::decode_sdo_request(f, node, q) == canopen::DecodeResult::kOk && !q.upload && (q.size < 1 || q.size > 4))
    __builtin_trap();
  canopen::SdoResponse r;
  (void)canopen::decode_sdo_response(f, node, r);
  (void)canopen::sdo_abort_text(r.abort_code);
  (void)canopen::to_string(canopen::decode_drive_state(static_cast<std::uint16_t>(f.data[0] | f.data[1] << 8)));
  canopen::PdoMapping m;
  static constexpr std::uint8_t kBits[] = {8, 16, 32};
  for (std::size_t i = 11; i < size && m.count < 8; ++i) {
    const std::uint8_t bits = kBits[data[i] % 3];
    if (m.bytes() + bits / 8 > 8) break;
    m.objects[m.count++] = canopen::MappedObject{static_cast<std::uint16_t>(0x6000 + data[i]), 0, bits};
  }
  std::array<std::int64_t, 8> values{};
  if (canopen::unpack_pdo(m, f, values) == canopen::DecodeResult::kOk) {
    can::CanFrame again;
    canopen::pack_pdo(m, values, again);
    for (std::uint8_t b = 0; b < again.dlc; ++b)
      if (again.data[b] != f.data[b]) __builtin_trap();  // unpack -> pack is the identity
  }
  return 0;
}
