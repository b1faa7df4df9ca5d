#pragma once
// A frame's capture time carried in its own pixels, as machine-vision cameras embed it
// (FLIR/Point Grey "embedded image information" writes the timestamp into the first
// pixels; GenICam chunk data is the same idea). An MJPEG stream read through OpenCV's
// VideoCapture loses every part header, so a stamp in the header (`X-Capture-Time-Ns`)
// never reaches the driver; one in the image survives the JPEG round trip. Non-RT.
//
// Layout (our own, served by `platehand hil`'s camera):
//   - the top kStampRows rows of the image; cells of kCellPx x kCellPx pixels, row-major,
//     as many per cell row as the width holds (80 at 640 px, so 2 cell rows);
//   - 96 bits, most significant first: magic 0x5048 ("PH"), the capture time as int64
//     nanoseconds on CLOCK_MONOTONIC, then CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF)
//     over the 10 bytes before it;
//   - a 1 bit is a white cell (255), a 0 bit a black one (0); a cell reads as the mean of
//     its inner 4x4 pixels against 128. Cells align with JPEG's 8x8 blocks, so a flat
//     block decodes to within a few grey levels at any usual quality.
// CLOCK_MONOTONIC is shared only on one host: a camera on another machine must stamp on
// a clock synchronised with the controller's (and then this is the wrong field).
#include <cstdint>
#include <optional>
#include <span>

namespace platehand::drivers::opencv_camera {

inline constexpr int kStampCellPx = 8;
inline constexpr int kStampBits = 96;
inline constexpr std::uint16_t kStampMagic = 0x5048;

// The rows the strip takes for an image `width_px` wide; 0 when it does not fit (fewer
// than 12 cells per row, or taller than the image).
int stamp_strip_rows(int width_px, int height_px) noexcept;

// Writes the strip into the top rows of an 8-bit grey image. False if it does not fit.
bool embed_capture_stamp(std::span<std::uint8_t> pixels, int width_px, int height_px, int stride_bytes,
                         std::int64_t stamp_ns) noexcept;

// The stamp in the strip; nullopt when the magic or the CRC does not match (no strip, or
// a damaged one).
std::optional<std::int64_t> read_capture_stamp(std::span<const std::uint8_t> pixels, int width_px, int height_px,
                                               int stride_bytes) noexcept;

// Overwrites the strip with the first row below it, so vision sees no pattern there.
void clear_capture_stamp(std::span<std::uint8_t> pixels, int width_px, int height_px, int stride_bytes) noexcept;

std::uint16_t crc16_ccitt_false(std::span<const std::uint8_t> bytes) noexcept;

}  // namespace platehand::drivers::opencv_camera
