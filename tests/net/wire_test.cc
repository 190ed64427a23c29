#include "scanimate/net/wire.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <random>

#include <opencv2/imgproc.hpp>

#include "testing/input_error.h"

namespace scanimate::net {
namespace {

using test_support::InputErrorOf;
using ::testing::HasSubstr;

// A body-like blob: an ellipse torso, a head and two limbs.
cv::Mat BodyMask(int width, int height, int shift = 0) {
  cv::Mat mask(height, width, CV_8UC1, cv::Scalar(0));
  const cv::Point centre(width / 2 + shift, height / 2);
  cv::ellipse(mask, centre, cv::Size(width / 10, height / 4), 0, 0, 360, cv::Scalar(255), -1);
  cv::circle(mask, centre - cv::Point(0, height / 3), height / 14, cv::Scalar(255), -1);
  cv::line(mask, centre, centre + cv::Point(width / 5, height / 6), cv::Scalar(255),
           std::max(1, width / 40));
  cv::line(mask, centre, centre + cv::Point(-width / 6, height / 3), cv::Scalar(255),
           std::max(1, width / 40));
  return mask;
}

bool SameMask(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::countNonZero(a != b) == 0;
}

SilhouetteMessage MakeSilhouette() {
  SilhouetteMessage message;
  message.envelope.sender = "camhost1/acquire";
  message.envelope.sequence = 41;
  message.camera = 3;
  message.camera_name = "cam3";
  message.stamp = {
      .frame_index = 1234, .device_timestamp_ns = 987654321012, .host_timestamp_ns = -5};
  message.mask = BodyMask(64, 48);
  message.flags = kFlagIncomplete | kFlagSynthetic;
  cv::Mat colour(48, 64, CV_8UC3, cv::Scalar(20, 120, 220));
  SetPreview(colour, 32, 80, &message);
  return message;
}

PoseMessage MakePose(int vertices = 10) {
  PoseMessage message;
  message.envelope.sender = "tracker";
  message.envelope.sequence = 7;
  message.stamp = {.frame_index = 9, .device_timestamp_ns = 100, .host_timestamp_ns = 200};
  for (int i = 0; i < kNumPoseParameters; ++i) message.parameters.push_back(0.1 * i - 1.0);
  message.vertices = VerticesF::Random(vertices, 3);
  return message;
}

ScanMessage MakeScan(int vertices = 20) {
  ScanMessage message;
  message.envelope.sender = "retarget";
  message.envelope.sequence = 1ull << 40;
  message.stamp = {.frame_index = 10, .device_timestamp_ns = 1, .host_timestamp_ns = 2};
  message.scan_id = "scans/alice.ply";
  message.vertices = VerticesF::Random(vertices, 3);
  return message;
}

// ---------------------------------------------------------------- codecs

TEST(MaskRle, RoundTripsMasksOfEveryShape) {
  std::mt19937 random(3);
  std::vector<cv::Mat> masks = {
      BodyMask(640, 480), BodyMask(33, 17, 5), cv::Mat(5, 7, CV_8UC1, cv::Scalar(0)),
      cv::Mat(5, 7, CV_8UC1, cv::Scalar(255)), cv::Mat(1, 1, CV_8UC1, cv::Scalar(255))};
  cv::Mat noise(31, 29, CV_8UC1);
  cv::randu(noise, 0, 2);
  masks.push_back(noise * 255);
  for (const cv::Mat& mask : masks) {
    const Bytes rle = EncodeMaskRle(mask);
    cv::Mat decoded;
    std::string why;
    ASSERT_TRUE(DecodeMaskRle(rle, mask.cols, mask.rows, &decoded, &why)) << why;
    EXPECT_TRUE(SameMask(mask, decoded));
  }
}

TEST(MaskRle, EncodesRunsAsDocumented) {
  cv::Mat mask(1, 200, CV_8UC1, cv::Scalar(0));
  mask.colRange(0, 3) = 255;  // starts with foreground: a first run of 0
  mask.colRange(3, 200) = 0;  // 197 background: two varint bytes
  EXPECT_EQ(EncodeMaskRle(mask), (Bytes{0, 3, 0xc5, 0x01}));
  cv::Mat any(1, 2, CV_8UC1, cv::Scalar(7));  // any non-zero is foreground
  cv::Mat decoded;
  ASSERT_TRUE(DecodeMaskRle(EncodeMaskRle(any), 2, 1, &decoded, nullptr));
  EXPECT_EQ(decoded.at<std::uint8_t>(0, 1), 255);
}

TEST(MaskRle, RejectsRunsThatDoNotCoverTheMaskExactly) {
  cv::Mat decoded;
  std::string why;
  EXPECT_FALSE(DecodeMaskRle(Bytes{5}, 2, 2, &decoded, &why));  // 5 > 4 pixels
  EXPECT_THAT(why, HasSubstr("more than"));
  EXPECT_FALSE(DecodeMaskRle(Bytes{1, 2}, 2, 2, &decoded, &why));  // 3 < 4
  EXPECT_THAT(why, HasSubstr("3 of 4"));
  EXPECT_FALSE(DecodeMaskRle(Bytes{2, 0, 2}, 2, 2, &decoded, &why));  // empty inner run
  EXPECT_THAT(why, HasSubstr("empty run"));
  EXPECT_FALSE(DecodeMaskRle(Bytes{0x84}, 2, 2, &decoded, &why));  // truncated varint
  EXPECT_FALSE(DecodeMaskRle(Bytes{0x80, 0x80, 0x80, 0x80, 0x80, 0x01}, 2, 2, &decoded, &why));
  EXPECT_FALSE(DecodeMaskRle(Bytes{}, 2, 2, &decoded, &why));
  // Over-long varints (found by fuzz_mask_rle): 2 written as 0x82 0x00.
  EXPECT_FALSE(DecodeMaskRle(Bytes{0x82, 0x00, 2}, 2, 2, &decoded, &why));
  // A hostile size is refused before anything is allocated.
  EXPECT_FALSE(DecodeMaskRle(Bytes{0xff, 0xff, 0xff, 0xff, 0x0f}, 100000, 100000, &decoded, &why));
  EXPECT_THAT(why, HasSubstr("outside"));
  EXPECT_TRUE(decoded.empty());
}

TEST(MaskPng, RoundTripsAndChecksTheSize) {
  const cv::Mat mask = BodyMask(160, 120);
  const Bytes png = EncodeMaskPng(mask);
  cv::Mat decoded;
  std::string why;
  ASSERT_TRUE(DecodeMaskPng(png, 160, 120, &decoded, &why)) << why;
  EXPECT_TRUE(SameMask(mask, decoded));
  EXPECT_FALSE(DecodeMaskPng(png, 160, 121, &decoded, &why));
  EXPECT_THAT(why, HasSubstr("header says"));
  Bytes truncated(png.begin(), png.begin() + png.size() / 2);
  EXPECT_FALSE(DecodeMaskPng(truncated, 160, 120, &decoded, &why));
  EXPECT_FALSE(DecodeMaskPng(Bytes(100, 0x42), 160, 120, &decoded, &why));
  EXPECT_THAT(why, HasSubstr("signature"));
}

TEST(MaskCodecs, EncodersRejectWhatCannotBeSent) {
  EXPECT_THAT(InputErrorOf([] { EncodeMaskRle(cv::Mat()); }), HasSubstr("CV_8UC1"));
  EXPECT_THAT(InputErrorOf([] { EncodeMaskPng(cv::Mat(2, 2, CV_16UC1)); }), HasSubstr("CV_8UC1"));
  EXPECT_THAT(InputErrorOf([] { EncodeMaskRle(cv::Mat(1, kMaxImageSide + 1, CV_8UC1)); }),
              HasSubstr("limit"));
}

// ---------------------------------------------------------------- messages

TEST(Silhouette, RoundTripsWithEitherEncodingAndAPreview) {
  const SilhouetteMessage message = MakeSilhouette();
  for (MaskEncoding encoding : {MaskEncoding::kRle, MaskEncoding::kPng}) {
    const WireMessage wire = EncodeSilhouette(message, encoding);
    EXPECT_EQ(wire.topic, "sil");
    ASSERT_EQ(wire.frames.size(), 3u);
    DecodeError error;
    const auto decoded = DecodeSilhouette(View(wire), &error);
    ASSERT_TRUE(decoded) << error.message;
    EXPECT_EQ(decoded->envelope, message.envelope);
    EXPECT_EQ(decoded->camera, 3);
    EXPECT_EQ(decoded->camera_name, "cam3");
    EXPECT_EQ(decoded->stamp, message.stamp);
    EXPECT_EQ(decoded->flags, message.flags);
    EXPECT_TRUE(SameMask(decoded->mask, message.mask));
    EXPECT_EQ(decoded->preview_jpeg, message.preview_jpeg);
    EXPECT_EQ(decoded->preview_width, 32);
    EXPECT_EQ(decoded->preview_height, 24);
    const cv::Mat preview = DecodePreview(*decoded);
    ASSERT_EQ(preview.size(), cv::Size(32, 24));
    EXPECT_NEAR(preview.at<cv::Vec3b>(10, 10)[2], 220, 6);
  }
}

TEST(Silhouette, WithoutPreviewHasTwoFrames) {
  SilhouetteMessage message = MakeSilhouette();
  message.preview_jpeg.clear();
  message.preview_width = message.preview_height = 0;
  const WireMessage wire = EncodeSilhouette(message);
  EXPECT_EQ(wire.frames.size(), 2u);
  const auto decoded = DecodeSilhouette(View(wire));
  ASSERT_TRUE(decoded);
  EXPECT_TRUE(decoded->preview_jpeg.empty());
  EXPECT_TRUE(DecodePreview(*decoded).empty());
}

TEST(Silhouette, EncoderRejectsBadMessages) {
  SilhouetteMessage message = MakeSilhouette();
  message.camera_name.assign(kMaxNameBytes + 1, 'x');
  EXPECT_THAT(InputErrorOf([&] { EncodeSilhouette(message); }), HasSubstr("camera name"));
  message = MakeSilhouette();
  message.preview_jpeg.clear();
  EXPECT_THAT(InputErrorOf([&] { EncodeSilhouette(message); }), HasSubstr("without a preview"));
  message = MakeSilhouette();
  message.camera = -1;
  EXPECT_THAT(InputErrorOf([&] { EncodeSilhouette(message); }), HasSubstr("negative"));
}

TEST(Pose, RoundTrips) {
  const PoseMessage message = MakePose();
  const WireMessage wire = EncodePose(message);
  EXPECT_EQ(wire.topic, "pose");
  ASSERT_EQ(wire.frames.size(), 2u);
  EXPECT_EQ(wire.frames[1].size(), 10u * 3 * sizeof(float));
  DecodeError error;
  const auto decoded = DecodePose(View(wire), &error);
  ASSERT_TRUE(decoded) << error.message;
  EXPECT_EQ(decoded->envelope, message.envelope);
  EXPECT_EQ(decoded->stamp, message.stamp);
  EXPECT_EQ(decoded->parameters, message.parameters);
  EXPECT_EQ(decoded->vertices, message.vertices);
  EXPECT_THAT(InputErrorOf([] {
                PoseMessage bad = MakePose();
                bad.parameters.pop_back();
                EncodePose(bad);
              }),
              HasSubstr("38 pose parameters"));
  EXPECT_THAT(InputErrorOf([] {
                PoseMessage bad = MakePose();
                bad.vertices(2, 1) = std::nanf("");
                EncodePose(bad);
              }),
              HasSubstr("not finite"));
}

TEST(Scan, RoundTripsIncludingNoVertices) {
  for (int count : {20, 0}) {
    const ScanMessage message = MakeScan(count);
    const WireMessage wire = EncodeScan(message);
    EXPECT_EQ(wire.topic, "scan");
    DecodeError error;
    const auto decoded = DecodeScan(View(wire), &error);
    ASSERT_TRUE(decoded) << error.message;
    EXPECT_EQ(decoded->envelope, message.envelope);
    EXPECT_EQ(decoded->stamp, message.stamp);
    EXPECT_EQ(decoded->scan_id, message.scan_id);
    EXPECT_EQ(decoded->vertices, message.vertices);
  }
}

// ---------------------------------------------------------------- garbage

// Every decoder on one message; returns the drop reason or nullopt if decoded.
using Decoder = std::function<std::optional<DropReason>(const WireView&, DecodeStats*)>;

template <class Decode>
Decoder Counting(Decode decode) {
  return [decode](const WireView& view, DecodeStats* stats) -> std::optional<DropReason> {
    DecodeError error;
    error.message.clear();
    if (decode(view, &error)) {
      stats->CountDecoded();
      return std::nullopt;
    }
    EXPECT_FALSE(error.message.empty()) << "a drop without a reason";
    stats->CountDropped(error);
    return error.reason;
  };
}

struct Case {
  std::string name;
  WireMessage valid;
  Decoder decode;
};

std::vector<Case> AllCases() {
  return {{"silhouette-rle", EncodeSilhouette(MakeSilhouette(), MaskEncoding::kRle),
           Counting([](const WireView& v, DecodeError* e) { return DecodeSilhouette(v, e); })},
          {"silhouette-png", EncodeSilhouette(MakeSilhouette(), MaskEncoding::kPng),
           Counting([](const WireView& v, DecodeError* e) { return DecodeSilhouette(v, e); })},
          {"pose", EncodePose(MakePose()),
           Counting([](const WireView& v, DecodeError* e) { return DecodePose(v, e); })},
          {"scan", EncodeScan(MakeScan()),
           Counting([](const WireView& v, DecodeError* e) { return DecodeScan(v, e); })}};
}

TEST(Decoders, RejectTruncatedFramesWithAReason) {
  for (const Case& c : AllCases()) {
    SCOPED_TRACE(c.name);
    DecodeStats stats;
    ASSERT_EQ(c.decode(View(c.valid), &stats), std::nullopt);
    for (std::size_t frame = 0; frame < c.valid.frames.size(); ++frame) {
      const std::size_t size = c.valid.frames[frame].size();
      // A header's last bytes may be alignment padding: cutting them is
      // harmless, so the header is cut harder; a payload must be exact.
      const std::size_t last = frame == 0 ? size - 16 : size - 1;
      for (std::size_t keep : {std::size_t{0}, std::size_t{1}, size / 2, last}) {
        WireMessage cut = c.valid;
        cut.frames[frame].resize(keep);
        EXPECT_NE(c.decode(View(cut), &stats), std::nullopt)
            << "frame " << frame << " kept " << keep;
      }
    }
    // Missing and extra frames.
    WireMessage fewer = c.valid;
    fewer.frames.pop_back();
    EXPECT_EQ(c.decode(View(fewer), &stats), DropReason::kFrameCount);
    WireMessage more = c.valid;
    more.frames.push_back(Bytes{1, 2, 3});
    EXPECT_EQ(c.decode(View(more), &stats), DropReason::kFrameCount);
    WireMessage none = c.valid;
    none.frames.clear();
    EXPECT_EQ(c.decode(View(none), &stats), DropReason::kFrameCount);
    EXPECT_EQ(stats.decoded, 1u);
    EXPECT_EQ(stats.TotalDropped(), 4 * c.valid.frames.size() + 3);
  }
}

TEST(Decoders, SurviveEveryBitFlipOfTheHeader) {
  for (const Case& c : AllCases()) {
    SCOPED_TRACE(c.name);
    DecodeStats stats;
    std::uint64_t attempts = 0;
    for (std::size_t byte = 0; byte < c.valid.frames[0].size(); ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        WireMessage flipped = c.valid;
        flipped.frames[0][byte] ^= static_cast<std::uint8_t>(1u << bit);
        c.decode(View(flipped), &stats);  // decoded (a flipped value) or dropped, never a crash
        ++attempts;
      }
    }
    EXPECT_EQ(stats.decoded + stats.TotalDropped(), attempts);
    EXPECT_GT(stats.TotalDropped(), 0u);
    // Flipping the identifier is always caught.
    WireMessage flipped = c.valid;
    flipped.frames[0][5] ^= 1;
    EXPECT_EQ(c.decode(View(flipped), &stats), DropReason::kBadHeader);
  }
}

TEST(Decoders, RejectBitFlippedPayloads) {
  for (const Case& c : AllCases()) {
    SCOPED_TRACE(c.name);
    DecodeStats stats;
    WireMessage flipped = c.valid;
    if (c.name == "pose" || c.name == "scan") {
      // An exponent of all ones: not finite.
      flipped.frames[1][3] = 0x7f;
      flipped.frames[1][2] = 0xff;
      EXPECT_EQ(c.decode(View(flipped), &stats), DropReason::kBadPayload);
    } else {
      // RLE: the last run changes; PNG: a byte inside IDAT breaks its CRC.
      const std::size_t at = c.name == "silhouette-png" ? 45 : flipped.frames[1].size() - 1;
      flipped.frames[1][at] ^= 0x55;
      EXPECT_EQ(c.decode(View(flipped), &stats), DropReason::kBadPayload);
    }
  }
}

TEST(Decoders, RejectForeignMessages) {
  std::mt19937 random(11);
  const std::vector<Case> cases = AllCases();
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    DecodeStats stats;
    // Random bytes of every length in the header frame.
    for (int length = 0; length < 300; ++length) {
      WireMessage garbage = c.valid;
      garbage.frames[0].resize(length);
      for (auto& b : garbage.frames[0]) b = static_cast<std::uint8_t>(random());
      EXPECT_EQ(c.decode(View(garbage), &stats), DropReason::kBadHeader);
    }
    // Random bytes behind a valid identifier.
    for (int trial = 0; trial < 300; ++trial) {
      WireMessage garbage = c.valid;
      for (std::size_t i = 0; i < garbage.frames[0].size(); ++i)
        if (i < 4 || i >= 8) garbage.frames[0][i] = static_cast<std::uint8_t>(random());
      EXPECT_NE(c.decode(View(garbage), &stats), std::nullopt);
    }
    // Another kind's message under this topic, and this message under another topic.
    for (const Case& other : cases) {
      if (other.valid.topic == c.valid.topic) continue;
      WireMessage foreign = other.valid;
      foreign.topic = c.valid.topic;
      EXPECT_EQ(c.decode(View(foreign), &stats), DropReason::kWrongKind) << other.name;
    }
    WireMessage wrong_topic = c.valid;
    wrong_topic.topic = "silx";
    EXPECT_EQ(c.decode(View(wrong_topic), &stats), DropReason::kWrongTopic);
    EXPECT_EQ(stats.decoded, 0u);
    EXPECT_EQ(stats.Dropped(DropReason::kWrongTopic), 1u);
    EXPECT_THAT(stats.Summary(), HasSubstr("wrong-topic 1"));
  }
}

TEST(Decoders, RejectAnotherMajorVersion) {
  // Build headers by hand with the schema's field layout through the public
  // encoder, then patch the version fields: find them by their values.
  const WireMessage valid = EncodeScan(MakeScan());
  // The envelope's version_major (1) and version_minor (0) are adjacent
  // uint16 fields; locate "01 00 00 00" ... instead of guessing offsets, flip
  // every 2-byte window that holds 1 to 2 and check one of them reports
  // kWrongVersion.
  bool saw_wrong_version = false;
  for (std::size_t i = 0; i + 1 < valid.frames[0].size(); ++i) {
    if (valid.frames[0][i] != kVersionMajor || valid.frames[0][i + 1] != 0) continue;
    WireMessage patched = valid;
    patched.frames[0][i] = kVersionMajor + 1;
    DecodeError error;
    if (!DecodeScan(View(patched), &error) && error.reason == DropReason::kWrongVersion) {
      saw_wrong_version = true;
      EXPECT_THAT(error.message, HasSubstr("version 2."));
    }
  }
  EXPECT_TRUE(saw_wrong_version);
}

TEST(Decoders, RefuseHostileSizesBeforeAllocating) {
  // A scan header announcing more vertices than the limit, with a frame to match
  // the header's claim absent: limits, not an allocation.
  ScanMessage message = MakeScan(1);
  WireMessage wire = EncodeScan(message);
  // Announce 2^31 vertices by patching the vertex_count (value 1) field.
  bool patched_one = false;
  for (std::size_t i = 8; i + 3 < wire.frames[0].size(); ++i) {
    if (std::memcmp(&wire.frames[0][i], "\x01\x00\x00\x00", 4) != 0) continue;
    WireMessage patched = wire;
    patched.frames[0][i + 3] = 0x80;
    DecodeError error;
    if (!DecodeScan(View(patched), &error) && error.reason == DropReason::kLimits) {
      patched_one = true;
      EXPECT_THAT(error.message, HasSubstr("over the limit"));
    }
  }
  EXPECT_TRUE(patched_one);
}

TEST(DecodeStats, SummarisesByReason) {
  DecodeStats stats;
  stats.CountDecoded();
  stats.CountDropped({DropReason::kBadHeader, "x"});
  stats.CountDropped({DropReason::kBadHeader, "y"});
  stats.CountDropped({DropReason::kLimits, "z"});
  EXPECT_EQ(stats.TotalDropped(), 3u);
  EXPECT_EQ(stats.Summary(), "decoded 1, dropped 3 (bad-header 2, limits 1)");
}

}  // namespace
}  // namespace scanimate::net
