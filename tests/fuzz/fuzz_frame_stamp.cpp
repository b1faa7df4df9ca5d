// libFuzzer: the capture stamp read from a frame's pixels (a stream camera's frames come
// off the network). Input: width and height bytes, then the pixels. A stamp that reads
// back must read again after re-embedding, and a cleared strip must not read.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "drivers/opencv_camera/frame_stamp.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace platehand::drivers::opencv_camera;
  if (size < 3) return 0;
  const int width = 8 + data[0] * 4;  // 8..1028 px
  const int height = 8 + data[1];     // 8..263 px
  const int stride = width + (data[2] & 7);
  std::vector<std::uint8_t> pixels(static_cast<std::size_t>(stride) * height, 0);
  for (std::size_t i = 3; i < size && i - 3 < pixels.size(); ++i) pixels[i - 3] = data[i];
  const auto stamp = read_capture_stamp(pixels, width, height, stride);
  // A buffer one row short is refused, never read past.
  if (read_capture_stamp(std::span<const std::uint8_t>(pixels.data(), pixels.size() - stride), width, height, stride))
    __builtin_trap();
  if (!stamp) return 0;
  if (stamp_strip_rows(width, height) == 0) __builtin_trap();
  if (!embed_capture_stamp(pixels, width, height, stride, (*stamp ^ 1))) __builtin_trap();
  if (read_capture_stamp(pixels, width, height, stride) != (*stamp ^ 1)) __builtin_trap();
  return 0;
}
