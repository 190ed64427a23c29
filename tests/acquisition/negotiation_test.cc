// The device backends' pure negotiation and decoding, without a device.
#include "scanimate/acquisition/negotiation.h"
#include "scanimate/core/image_codec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace scanimate::acquisition {
namespace {

using ::testing::HasSubstr;

constexpr std::uint32_t kYuyv = V4l2Fourcc('Y', 'U', 'Y', 'V');
constexpr std::uint32_t kMjpg = V4l2Fourcc('M', 'J', 'P', 'G');
constexpr std::uint32_t kH264 = V4l2Fourcc('H', '2', '6', '4');

// A typical UVC webcam: YUYV up to 640x480, MJPEG up to 1920x1080.
std::vector<V4l2FormatDescription> Webcam() {
  V4l2FormatDescription yuyv{kYuyv, {{640, 480}, {320, 240}, {160, 120}}};
  V4l2FormatDescription mjpg{kMjpg, {{1920, 1080}, {1280, 720}, {640, 480}}};
  V4l2FormatDescription h264{kH264, {{1920, 1080}}};
  return {h264, mjpg, yuyv};
}

TEST(V4l2NegotiationTest, PrefersYuyvAtTheRequestedSize) {
  SettingsResult result;
  const auto choice = NegotiateV4l2Format(Webcam(), FrameSize{640, 480}, &result);
  ASSERT_TRUE(choice);
  EXPECT_EQ(choice->fourcc, kYuyv);
  EXPECT_EQ(choice->raw, RawFormat::kYuyv);
  EXPECT_EQ(choice->size, (FrameSize{640, 480}));
  EXPECT_EQ(result.status, SettingsResult::Status::kValid) << result.Summary();
}

TEST(V4l2NegotiationTest, TakesMjpegWhenOnlyItOffersTheSize) {
  SettingsResult result;
  const auto choice = NegotiateV4l2Format(Webcam(), FrameSize{1280, 720}, &result);
  ASSERT_TRUE(choice);
  EXPECT_EQ(V4l2FourccName(choice->fourcc), "MJPG");
  EXPECT_EQ(choice->size, (FrameSize{1280, 720}));
  EXPECT_EQ(result.status, SettingsResult::Status::kValid);
}

TEST(V4l2NegotiationTest, NearestSizeIsAdjustedAndSaysSo) {
  SettingsResult result;
  const auto choice = NegotiateV4l2Format(Webcam(), FrameSize{1000, 700}, &result);
  ASSERT_TRUE(choice);
  EXPECT_EQ(result.status, SettingsResult::Status::kAdjusted);
  EXPECT_EQ(choice->size, (FrameSize{640, 480}));  // YUYV's nearest
  EXPECT_THAT(result.Summary(), HasSubstr("1000x700 is not offered"));
}

TEST(V4l2NegotiationTest, NoRequestTakesTheLargestSize) {
  SettingsResult result;
  const auto choice = NegotiateV4l2Format(Webcam(), std::nullopt, &result);
  ASSERT_TRUE(choice);
  EXPECT_EQ(choice->fourcc, kYuyv);
  EXPECT_EQ(choice->size, (FrameSize{640, 480}));
}

TEST(V4l2NegotiationTest, StepwiseSizesSnapToTheSteps) {
  V4l2FormatDescription stepwise{kYuyv, {}, 16, 1280, 16, 16, 720, 8};
  SettingsResult result;
  const auto choice = NegotiateV4l2Format({stepwise}, FrameSize{642, 480}, &result);
  ASSERT_TRUE(choice);
  EXPECT_EQ(choice->size, (FrameSize{640, 480}));
  EXPECT_EQ(result.status, SettingsResult::Status::kAdjusted);
}

TEST(V4l2NegotiationTest, NothingDecodableIsInvalidAndListsTheFormats) {
  SettingsResult result;
  const auto choice = NegotiateV4l2Format({{kH264, {{1920, 1080}}}}, std::nullopt, &result);
  EXPECT_FALSE(choice);
  EXPECT_EQ(result.status, SettingsResult::Status::kInvalid);
  EXPECT_THAT(result.Summary(), HasSubstr("offers H264"));
}

TEST(V4l2NegotiationTest, DriverReplyWithAnotherSizeIsAdjusted) {
  SettingsResult result;
  const V4l2Choice asked{kYuyv, RawFormat::kYuyv, {640, 480}};
  const auto reply = CheckV4l2Reply(asked, kYuyv, {352, 288}, &result);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->size, (FrameSize{352, 288}));
  EXPECT_EQ(result.status, SettingsResult::Status::kAdjusted);
  EXPECT_THAT(result.Summary(), HasSubstr("the driver chose 352x288"));
  SettingsResult bad;
  EXPECT_FALSE(CheckV4l2Reply(asked, kH264, {640, 480}, &bad));
  EXPECT_EQ(bad.status, SettingsResult::Status::kInvalid);
}

TEST(V4l2NegotiationTest, FrameRateTakesTheNearestInterval) {
  SettingsResult result;
  EXPECT_DOUBLE_EQ(NegotiateFrameRate({30, 15, 7.5}, 30, &result), 30);
  EXPECT_EQ(result.status, SettingsResult::Status::kValid);
  EXPECT_DOUBLE_EQ(NegotiateFrameRate({30, 15, 7.5}, 25, &result), 30);
  EXPECT_EQ(result.status, SettingsResult::Status::kAdjusted);
  EXPECT_THAT(result.Summary(), HasSubstr("25 fps is not offered; using 30 fps"));
}

TEST(LibcameraNegotiationTest, PrefersPackedBgrThenYuyv) {
  SettingsResult result;
  EXPECT_EQ(NegotiateLibcameraFormat({"NV12", "YUYV", "RGB888"}, &result), "RGB888");
  EXPECT_EQ(NegotiateLibcameraFormat({"NV12", "MJPEG", "YUYV"}, &result), "YUYV");
  EXPECT_EQ(result.status, SettingsResult::Status::kValid);
  EXPECT_FALSE(NegotiateLibcameraFormat({"NV12", "SRGGB10"}, &result));
  EXPECT_EQ(result.status, SettingsResult::Status::kInvalid);
  EXPECT_THAT(result.Summary(), HasSubstr("offers NV12, SRGGB10"));
  EXPECT_EQ(RawFormatOfLibcamera("RGB888"), RawFormat::kBgr24);  // DRM order: B, G, R in memory
}

TEST(LibcameraNegotiationTest, ValidationChangesAreAdjusted) {
  SettingsResult same;
  CheckLibcameraValidation("YUYV", FrameSize{640, 480}, "YUYV", {640, 480}, &same);
  EXPECT_EQ(same.status, SettingsResult::Status::kValid);
  SettingsResult changed;
  CheckLibcameraValidation("RGB888", FrameSize{641, 480}, "XRGB8888", {640, 480}, &changed);
  EXPECT_EQ(changed.status, SettingsResult::Status::kAdjusted);
  EXPECT_EQ(changed.messages.size(), 2u);
}

TEST(DecodeFrameTest, YuyvGreyAndColourDecodeToBgr) {
  // Two pixels per 4 bytes: Y0 U Y1 V. Neutral chroma (128) = grey.
  std::vector<unsigned char> yuyv = {200, 128, 200, 128, 50, 128, 50, 128};
  const cv::Mat grey = DecodeFrame(RawFormat::kYuyv, yuyv.data(), yuyv.size(), 2, 2);
  ASSERT_EQ(grey.type(), CV_8UC3);
  ASSERT_EQ(grey.size(), cv::Size(2, 2));
  const cv::Vec3b top = grey.at<cv::Vec3b>(0, 0), bottom = grey.at<cv::Vec3b>(1, 1);
  EXPECT_NEAR(top[0], top[2], 2);
  EXPECT_GT(top[1], bottom[1] + 100);
  // Strong V (Cr) = red.
  std::vector<unsigned char> red = {120, 100, 120, 230};
  const cv::Vec3b pixel =
      DecodeFrame(RawFormat::kYuyv, red.data(), red.size(), 2, 1).at<cv::Vec3b>(0, 0);
  EXPECT_GT(pixel[2], pixel[0] + 80);
  EXPECT_TRUE(DecodeFrame(RawFormat::kYuyv, yuyv.data(), 7, 2, 2).empty());  // too short
}

TEST(DecodeFrameTest, MjpegDecodesAndGarbageIsEmpty) {
  cv::Mat image(48, 64, CV_8UC3, cv::Scalar(20, 200, 90));
  const std::vector<std::uint8_t> jpeg = EncodeJpeg(image, 95);
  const cv::Mat decoded = DecodeFrame(RawFormat::kMjpeg, jpeg.data(), jpeg.size(), 64, 48);
  ASSERT_EQ(decoded.size(), image.size());
  EXPECT_NEAR(cv::mean(decoded)[1], 200, 4);
  std::vector<unsigned char> garbage(100, 7);
  EXPECT_TRUE(DecodeFrame(RawFormat::kMjpeg, garbage.data(), garbage.size(), 64, 48).empty());
  // A valid JPEG of another size is not this stream's frame.
  EXPECT_TRUE(DecodeFrame(RawFormat::kMjpeg, jpeg.data(), jpeg.size(), 32, 48).empty());
}

TEST(DecodeFrameTest, RgbOrderAndStrides) {
  // 2x1 RGB with 2 bytes of row padding.
  std::vector<unsigned char> rgb = {255, 0, 0, 0, 0, 255, 9, 9};
  const cv::Mat bgr = DecodeFrame(RawFormat::kRgb24, rgb.data(), rgb.size(), 2, 1, 8);
  ASSERT_EQ(bgr.type(), CV_8UC3);
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 0), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(bgr.at<cv::Vec3b>(0, 1), cv::Vec3b(255, 0, 0));
}

TEST(BayerTest, GenicamPatternsMapToOpenCvCodes) {
  // A BGGR mosaic of a pure blue image decodes blue only with BayerBG8's code.
  cv::Mat mosaic(8, 8, CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < 8; y += 2) {
    for (int x = 0; x < 8; x += 2) mosaic.at<unsigned char>(y, x) = 200;  // B sites
  }
  cv::Mat bgr;
  cv::cvtColor(mosaic, bgr, *BayerToBgrCode("BayerBG8"));
  const cv::Vec3b centre = bgr.at<cv::Vec3b>(4, 4);
  EXPECT_GT(centre[0], 150);
  EXPECT_LT(centre[2], 30);
  cv::cvtColor(mosaic, bgr, *BayerToBgrCode("BayerRG8"));  // read as RGGB: red
  EXPECT_GT(bgr.at<cv::Vec3b>(4, 4)[2], 150);
  EXPECT_TRUE(BayerToBgrCode("BayerGR8"));
  EXPECT_TRUE(BayerToBgrCode("BayerGB8"));
  EXPECT_FALSE(BayerToBgrCode("Mono8"));
}

TEST(BackoffTest, DoublesUpToTheCap) {
  EXPECT_DOUBLE_EQ(BackoffDelay(0, 0.2, 5), 0.2);
  EXPECT_DOUBLE_EQ(BackoffDelay(1, 0.2, 5), 0.4);
  EXPECT_DOUBLE_EQ(BackoffDelay(3, 0.2, 5), 1.6);
  EXPECT_DOUBLE_EQ(BackoffDelay(5, 0.2, 5), 5);
  EXPECT_DOUBLE_EQ(BackoffDelay(50, 0.2, 5), 5);
}

}  // namespace
}  // namespace scanimate::acquisition
