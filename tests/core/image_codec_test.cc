// PNG and JPEG (core/image_codec.h): exact round trips, conversions, files
// written by another encoder, and every failure named.
#include "scanimate/core/image_codec.h"

#include <array>
#include <filesystem>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "scanimate/core/error.h"
#include "testing/temp_folder.h"

namespace scanimate {
namespace {

namespace fs = std::filesystem;
using test_support::TempFolder;
using ::testing::HasSubstr;

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

cv::Mat Noise(int type) {
  cv::Mat image(37, 53, type);  // odd sizes: no row padding hides an error
  cv::randu(image, 0, 256);
  return image;
}

TEST(ImageCodecTest, PngRoundTripsGreyAndBgrBitExactAtEveryLevel) {
  for (int type : {CV_8UC1, CV_8UC3}) {
    const cv::Mat image = Noise(type);
    for (int level : {0, 1, 9}) {
      const std::vector<std::uint8_t> png = EncodePng(image, level);
      const ImageColour colour = type == CV_8UC1 ? ImageColour::kGrey : ImageColour::kBgr;
      EXPECT_TRUE(Identical(DecodeImageBytes(png, colour), image)) << type << " level " << level;
    }
  }
  // A view into a larger image (rows not contiguous) encodes its own pixels.
  const cv::Mat big = Noise(CV_8UC1);
  const cv::Mat part = big(cv::Rect(3, 2, 20, 10));
  EXPECT_TRUE(Identical(DecodeImageBytes(EncodePng(part), ImageColour::kGrey), part));
}

TEST(ImageCodecTest, ChannelOrderIsBgrAndConversionsAreOpenCvs) {
  cv::Mat bgr(4, 4, CV_8UC3, cv::Scalar(10, 100, 200));  // B, G, R
  const std::vector<std::uint8_t> png = EncodePng(bgr);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 100, 200)) << "the image is left as it was";
  const cv::Mat back = DecodeImageBytes(png, ImageColour::kBgr);
  EXPECT_EQ(back.at<cv::Vec3b>(0, 0), cv::Vec3b(10, 100, 200));
  cv::Mat expected_grey;
  cv::cvtColor(bgr, expected_grey, cv::COLOR_BGR2GRAY);
  EXPECT_TRUE(Identical(DecodeImageBytes(png, ImageColour::kGrey), expected_grey));
  const cv::Mat grey(3, 5, CV_8UC1, cv::Scalar(77));
  EXPECT_EQ(DecodeImageBytes(EncodePng(grey), ImageColour::kBgr).at<cv::Vec3b>(2, 4),
            cv::Vec3b(77, 77, 77));
}

// A 2x1 RGBA PNG written by Python's zlib (not by libspng): a red opaque
// pixel, a green half-transparent one. The alpha is dropped, as OpenCV's
// imread does.
TEST(ImageCodecTest, ReadsAnRgbaPngFromAnotherEncoder) {
  const std::vector<std::uint8_t> png = {
      0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a, 0x00, 0x00, 0x00, 0x0d, 0x49, 0x48, 0x44,
      0x52, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x01, 0x08, 0x06, 0x00, 0x00, 0x00, 0xf4,
      0x22, 0x7f, 0x8a, 0x00, 0x00, 0x00, 0x0f, 0x49, 0x44, 0x41, 0x54, 0x78, 0x9c, 0x63, 0xf8,
      0xcf, 0xc0, 0xf0, 0x1f, 0x08, 0x1b, 0x00, 0x10, 0x79, 0x03, 0x7e, 0x7d, 0x63, 0xce, 0xd7,
      0x00, 0x00, 0x00, 0x00, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82};
  std::string why;
  const cv::Mat image = DecodeImageBytes(png, ImageColour::kBgr, &why);
  ASSERT_EQ(image.size(), cv::Size(2, 1)) << why;
  EXPECT_EQ(image.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(image.at<cv::Vec3b>(0, 1), cv::Vec3b(0, 255, 0));
}

TEST(ImageCodecTest, JpegRoundTripsCloseToTheImage) {
  cv::Mat bgr(48, 64, CV_8UC3, cv::Scalar(20, 200, 90));
  cv::circle(bgr, {32, 24}, 10, cv::Scalar(250, 10, 10), cv::FILLED);
  const std::vector<std::uint8_t> jpeg = EncodeJpeg(bgr, 95);
  const cv::Mat back = DecodeImageBytes(jpeg, ImageColour::kBgr);
  ASSERT_EQ(back.size(), bgr.size());
  EXPECT_LT(cv::norm(back, bgr, cv::NORM_L1) / bgr.total() / 3, 6.0);
  EXPECT_NEAR(back.at<cv::Vec3b>(24, 32)[0], 250, 12) << "the blue disc is where it was";
  const cv::Mat grey = DecodeImageBytes(EncodeJpeg(Noise(CV_8UC1), 90), ImageColour::kGrey);
  EXPECT_EQ(grey.type(), CV_8UC1);
  EXPECT_THROW(EncodeJpeg(bgr, 0), InputError);
}

TEST(ImageCodecTest, BadBytesGiveAnEmptyImageAndTheReason) {
  std::string why;
  EXPECT_TRUE(DecodeImageBytes({}, ImageColour::kGrey, &why).empty());
  EXPECT_EQ(why, "empty");
  const std::vector<std::uint8_t> text = {'h', 'e', 'l', 'l', 'o', ' ', 'p', 'n', 'g'};
  EXPECT_TRUE(DecodeImageBytes(text, ImageColour::kGrey, &why).empty());
  EXPECT_THAT(why, HasSubstr("neither PNG nor JPEG"));

  std::vector<std::uint8_t> png = EncodePng(Noise(CV_8UC3));
  std::vector<std::uint8_t> truncated(png.begin(), png.begin() + png.size() / 2);
  EXPECT_TRUE(DecodeImageBytes(truncated, ImageColour::kBgr, &why).empty());
  EXPECT_THAT(why, HasSubstr("PNG: "));
  png[png.size() / 2] ^= 0xFF;  // a flipped byte: the chunk's CRC no longer matches
  EXPECT_TRUE(DecodeImageBytes(png, ImageColour::kBgr, &why).empty());
  EXPECT_THAT(why, HasSubstr("PNG: "));

  std::vector<std::uint8_t> jpeg = EncodeJpeg(Noise(CV_8UC3), 90);
  jpeg.resize(20);
  EXPECT_TRUE(DecodeImageBytes(jpeg, ImageColour::kBgr, &why).empty());
  EXPECT_THAT(why, HasSubstr("JPEG: "));

  // Over the side limit: refused from the header, before the pixels.
  const std::vector<std::uint8_t> wide = EncodePng(cv::Mat(2, 300, CV_8UC1, cv::Scalar(0)));
  EXPECT_TRUE(DecodeImageBytes(wide, ImageColour::kGrey, &why, 256).empty());
  EXPECT_THAT(why, HasSubstr("PNG: "));
  EXPECT_FALSE(DecodeImageBytes(wide, ImageColour::kGrey, &why, 300).empty());

  EXPECT_THROW(EncodePng(cv::Mat()), InputError);
  EXPECT_THROW(EncodePng(cv::Mat(2, 2, CV_16UC1)), InputError);
  EXPECT_THROW(EncodePng(Noise(CV_8UC1), 10), InputError);
}

TEST(ImageCodecTest, FilesByTheirExtension) {
  TempFolder temp("image_codec");
  const cv::Mat image = Noise(CV_8UC3);
  WriteImageFile(temp.path() / "a.png", image);
  EXPECT_TRUE(Identical(ReadImageFile(temp.path() / "a.png", ImageColour::kBgr), image));
  WriteImageFile(temp.path() / "b.JPG", image);
  std::ifstream jpeg(temp.path() / "b.JPG", std::ios::binary);
  std::array<char, 3> start{};
  jpeg.read(start.data(), 3);
  EXPECT_EQ(static_cast<unsigned char>(start[0]), 0xFF) << "a JPEG, by its signature";
  EXPECT_EQ(ReadImageFile(temp.path() / "b.JPG", ImageColour::kBgr).size(), image.size());

  std::string why;
  EXPECT_TRUE(ReadImageFile(temp.path() / "missing.png", ImageColour::kBgr, &why).empty());
  EXPECT_EQ(why, "cannot be opened");
  try {
    WriteImageFile(temp.path() / "c.tiff", image);
    ADD_FAILURE() << "a .tiff was written";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("c.tiff"));
  }
  EXPECT_THROW(WriteImageFile(temp.path() / "no" / "such" / "folder.png", image), InputError);
}

}  // namespace
}  // namespace scanimate
