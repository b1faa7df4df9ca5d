// libFuzzer: RFT replies. Input bytes become a stream of frames (id selector, dlc, data)
// fed to the reply assembler; every complete reply is decoded.
#include <cstddef>
#include <cstdint>

#include "drivers/robotous_rft/rft_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers;
  robotous_rft::RftIds ids;
  robotous_rft::ReplyAssembler assembler(ids);
  std::size_t i = 0;
  while (i + 2 <= size) {
    can::CanFrame f;
    const std::uint8_t selector = data[i++];
    f.id = selector % 3 == 0 ? ids.response1 : selector % 3 == 1 ? ids.response2 : (selector << 3) & 0x7FF;
    f.dlc = static_cast<std::uint8_t>(data[i++] % 10);  // 8 and 9 included: invalid DLCs too
    for (std::size_t b = 0; b < 8 && i < size; ++b) f.data[b] = data[i++];
    if (assembler.feed(f) == robotous_rft::AssembleResult::kComplete) {
      const auto w = robotous_rft::decode_wrench(assembler.reply(), robotous_rft::RftScale{});
      for (int axis = 0; axis < 6; ++axis)
        if (!(w.wrench(axis) == w.wrench(axis))) __builtin_trap();  // never NaN
      if (w.overload_bits > 0x3F) __builtin_trap();
    }
  }
  return 0;
}
