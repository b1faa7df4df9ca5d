#include "drivers/opencv_camera/frame_stamp.hpp"

#include <array>
#include <cstring>

namespace platehand::drivers::opencv_camera {

namespace {
constexpr int kMinCellsPerRow = 12;

std::array<std::uint8_t, 12> stamp_bytes(std::int64_t stamp_ns) noexcept {
  std::array<std::uint8_t, 12> b{};
  b[0] = static_cast<std::uint8_t>(kStampMagic >> 8);
  b[1] = static_cast<std::uint8_t>(kStampMagic & 0xFF);
  const auto u = static_cast<std::uint64_t>(stamp_ns);
  for (int i = 0; i < 8; ++i) b[2 + i] = static_cast<std::uint8_t>(u >> (56 - 8 * i));
  const std::uint16_t crc = crc16_ccitt_false(std::span<const std::uint8_t>(b.data(), 10));
  b[10] = static_cast<std::uint8_t>(crc >> 8);
  b[11] = static_cast<std::uint8_t>(crc & 0xFF);
  return b;
}

bool bit_of(const std::array<std::uint8_t, 12>& b, int bit) noexcept { return (b[bit / 8] >> (7 - bit % 8)) & 1; }
}  // namespace

std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes) noexcept {
  std::uint16_t crc = 0xFFFF;
  for (const std::uint8_t byte : bytes) {
    crc = static_cast<std::uint16_t>(crc ^ (byte << 8));
    for (int k = 0; k < 8; ++k)
      crc = static_cast<std::uint16_t>((crc & 0x8000) ? (crc << 1) ^ 0x1021 : crc << 1);
  }
  return crc;
}

int stamp_strip_rows(int width_px, int height_px) noexcept {
  const int per_row = width_px / kStampCellPx;
  if (per_row < kMinCellsPerRow) return 0;
  const int rows = (kStampBits + per_row - 1) / per_row * kStampCellPx;
  return rows < height_px ? rows : 0;
}

bool embed_capture_stamp(std::span<std::uint8_t> pixels, int width_px, int height_px, int stride_bytes,
                         std::int64_t stamp_ns) noexcept {
  const int rows = stamp_strip_rows(width_px, height_px);
  if (rows == 0 || stride_bytes < width_px || pixels.size() < static_cast<std::size_t>(stride_bytes) * height_px)
    return false;
  const auto b = stamp_bytes(stamp_ns);
  const int per_row = width_px / kStampCellPx;
  for (int y = 0; y < rows; ++y) std::memset(pixels.data() + static_cast<std::size_t>(y) * stride_bytes, 0, width_px);
  for (int bit = 0; bit < kStampBits; ++bit) {
    if (!bit_of(b, bit)) continue;
    const int x0 = bit % per_row * kStampCellPx, y0 = bit / per_row * kStampCellPx;
    for (int y = y0; y < y0 + kStampCellPx; ++y)
      std::memset(pixels.data() + static_cast<std::size_t>(y) * stride_bytes + x0, 255, kStampCellPx);
  }
  return true;
}

std::optional<std::int64_t> read_capture_stamp(std::span<const std::uint8_t> pixels, int width_px, int height_px,
                                               int stride_bytes) noexcept {
  const int rows = stamp_strip_rows(width_px, height_px);
  if (rows == 0 || stride_bytes < width_px || pixels.size() < static_cast<std::size_t>(stride_bytes) * height_px)
    return std::nullopt;
  const int per_row = width_px / kStampCellPx;
  std::array<std::uint8_t, 12> b{};
  for (int bit = 0; bit < kStampBits; ++bit) {
    const int x0 = bit % per_row * kStampCellPx + 2, y0 = bit / per_row * kStampCellPx + 2;
    int sum = 0;
    for (int y = y0; y < y0 + 4; ++y)
      for (int x = x0; x < x0 + 4; ++x) sum += pixels[static_cast<std::size_t>(y) * stride_bytes + x];
    if (sum > 16 * 128) b[bit / 8] = static_cast<std::uint8_t>(b[bit / 8] | (1 << (7 - bit % 8)));
  }
  if (((b[0] << 8) | b[1]) != kStampMagic) return std::nullopt;
  if (crc16_ccitt_false(std::span<const std::uint8_t>(b.data(), 10)) != ((b[10] << 8) | b[11])) return std::nullopt;
  std::uint64_t u = 0;
  for (int i = 0; i < 8; ++i) u = (u << 8) | b[2 + i];
  return static_cast<std::int64_t>(u);
}

void clear_capture_stamp(std::span<std::uint8_t> pixels, int width_px, int height_px, int stride_bytes) noexcept {
  const int rows = stamp_strip_rows(width_px, height_px);
  if (rows == 0 || stride_bytes < width_px || pixels.size() < static_cast<std::size_t>(stride_bytes) * height_px) return;
  const std::uint8_t* below = pixels.data() + static_cast<std::size_t>(rows) * stride_bytes;
  for (int y = 0; y < rows; ++y) std::memcpy(pixels.data() + static_cast<std::size_t>(y) * stride_bytes, below, width_px);
}

}  // namespace platehand::drivers::opencv_camera
