#include "drivers/opencv_camera/frame_stamp.hpp"

#include <random>
#include <string_view>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace platehand::drivers::opencv_camera {
namespace {

std::span<std::uint8_t> span_of(cv::Mat& m) { return {m.data, m.step[0] * m.rows}; }

cv::Mat noisy_image(int width, int height, unsigned seed) {
  cv::Mat image(height, width, CV_8UC1);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> grey(40, 215);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) image.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(grey(rng));
  return image;
}

TEST(FrameStamp, CrcIsCcittFalse) {
  const std::string_view check = "123456789";  // the catalogue's check input
  EXPECT_EQ(crc16_ccitt_false(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(check.data()),
                                                            check.size())),
            0x29B1);
}

TEST(FrameStamp, SurvivesJpegAtUsualQualities) {
  for (const int quality : {50, 75, 90, 95}) {
    cv::Mat image = noisy_image(640, 480, static_cast<unsigned>(quality));
    const std::int64_t stamp = 1'765'000'123'456'789 + quality;
    ASSERT_TRUE(embed_capture_stamp(span_of(image), image.cols, image.rows, static_cast<int>(image.step[0]), stamp));
    std::vector<std::uint8_t> jpeg;
    ASSERT_TRUE(cv::imencode(".jpg", image, jpeg, {cv::IMWRITE_JPEG_QUALITY, quality}));
    cv::Mat decoded = cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
    const auto read = read_capture_stamp(span_of(decoded), decoded.cols, decoded.rows, static_cast<int>(decoded.step[0]));
    ASSERT_TRUE(read.has_value()) << "quality " << quality;
    EXPECT_EQ(*read, stamp) << "quality " << quality;
  }
}

TEST(FrameStamp, AnImageWithoutOrWithADamagedStripHasNoStamp) {
  cv::Mat image = noisy_image(640, 480, 7);
  EXPECT_FALSE(read_capture_stamp(span_of(image), 640, 480, static_cast<int>(image.step[0])).has_value());
  ASSERT_TRUE(embed_capture_stamp(span_of(image), 640, 480, static_cast<int>(image.step[0]), 42));
  ASSERT_EQ(read_capture_stamp(span_of(image), 640, 480, static_cast<int>(image.step[0])), 42);
  // Flip one stamp bit's cell (bit 40): the CRC no longer matches.
  const int x0 = 40 % 80 * kStampCellPx;
  for (int y = 0; y < kStampCellPx; ++y)
    for (int x = x0; x < x0 + kStampCellPx; ++x) image.at<std::uint8_t>(y, x) ^= 0xFF;
  EXPECT_FALSE(read_capture_stamp(span_of(image), 640, 480, static_cast<int>(image.step[0])).has_value());
}

TEST(FrameStamp, ClearingPaintsTheStripWithTheRowBelow) {
  cv::Mat image = noisy_image(640, 480, 3);
  ASSERT_TRUE(embed_capture_stamp(span_of(image), 640, 480, static_cast<int>(image.step[0]), 99));
  const int rows = stamp_strip_rows(640, 480);
  EXPECT_EQ(rows, 16);  // 96 bits at 80 cells a row
  clear_capture_stamp(span_of(image), 640, 480, static_cast<int>(image.step[0]));
  for (int y = 0; y < rows; ++y) EXPECT_EQ(cv::norm(image.row(y), image.row(rows), cv::NORM_INF), 0.0) << y;
  EXPECT_FALSE(read_capture_stamp(span_of(image), 640, 480, static_cast<int>(image.step[0])).has_value());
}

TEST(FrameStamp, TooSmallAnImageTakesNoStrip) {
  std::vector<std::uint8_t> pixels(88 * 8, 0);
  EXPECT_EQ(stamp_strip_rows(88, 8), 0);   // 11 cells a row
  EXPECT_EQ(stamp_strip_rows(96, 64), 0);  // 12 cells a row need 64 rows, the whole image
  EXPECT_EQ(stamp_strip_rows(96, 65), 64);
  EXPECT_FALSE(embed_capture_stamp(pixels, 88, 8, 88, 1));
  EXPECT_FALSE(read_capture_stamp(pixels, 88, 8, 88).has_value());
  EXPECT_FALSE(embed_capture_stamp(pixels, 640, 480, 640, 1));  // a buffer smaller than the image
}

}  // namespace
}  // namespace platehand::drivers::opencv_camera
