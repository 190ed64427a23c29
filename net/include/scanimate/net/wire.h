#pragma once
// The wire protocol (DESIGN.md "Wire protocol", docs/protocol.md): the
// messages the daemons publish, as plain structs, and their encoding into the
// frames of one ZeroMQ multipart message:
//
//   [topic "sil" | "pose" | "scan"] [header: FlatBuffer, core/schema/messages.fbs] [payload ...]
//
// Encoders throw InputError on a message that cannot be sent (an empty mask,
// a size over the limits). Decoders never throw and never crash on any bytes:
// they return std::nullopt with a DecodeError saying why, and subscribers
// count what they drop in a DecodeStats. No ZeroMQ type appears here, so the
// decoders run on raw bytes (tests/fuzz); net/wire_socket.h sends and
// receives these messages on sockets.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "scanimate/core/session.h"

namespace scanimate::net {

// Version of the header schema. A decoder rejects another major version;
// a newer minor version only adds fields, which an older decoder ignores.
inline constexpr std::uint16_t kVersionMajor = 1;
inline constexpr std::uint16_t kVersionMinor = 0;

inline constexpr std::string_view kSilhouetteTopic = "sil";
inline constexpr std::string_view kPoseTopic = "pose";
inline constexpr std::string_view kScanTopic = "scan";

// Limits a decoder enforces before it allocates, so a hostile header cannot
// make it allocate more than these allow (a 8192 x 8192 mask is 64 MiB; the
// vertex payloads are checked against the bytes actually received).
inline constexpr int kMaxImageSide = 8192;                  // mask and preview, pixels
inline constexpr std::size_t kMaxPreviewBytes = 16u << 20;  // preview JPEG
inline constexpr std::size_t kMaxNameBytes = 256;           // camera name, sender, scan id
inline constexpr std::uint32_t kMaxVertices = 10'000'000;   // pose and scan payloads
inline constexpr int kNumPoseParameters = 39;               // tracking's kNumDofs

using Bytes = std::vector<std::uint8_t>;
using ByteView = std::span<const std::uint8_t>;
// #V x 3 vertex positions (metres, the studio's world frame), row-major, as
// sent: float32 little-endian, x y z per vertex.
using VerticesF = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

// One multipart message: the topic frame, then `frames` (header first, then
// the payloads). What encoders return and what wire_socket.h sends.
struct WireMessage {
  std::string topic;
  std::vector<Bytes> frames;
  std::size_t ByteSize() const;  // all frames, topic included
};

// A borrowed view of a received message: what decoders read.
struct WireView {
  std::string_view topic;
  std::vector<ByteView> frames;  // header first, then payloads
};
WireView View(const WireMessage& message);

// Common to every message.
struct Envelope {
  std::string sender;          // host or daemon name of the publisher (<= kMaxNameBytes)
  std::uint64_t sequence = 0;  // per publisher and topic; a gap is a lost message
  std::uint16_t version_minor = kVersionMinor;  // decoded: the writer's minor version
  bool operator==(const Envelope&) const = default;
};

enum class MaskEncoding { kRle, kPng };
std::string_view ToString(MaskEncoding encoding);
// The encoding publishers use unless configured (the smaller and faster one
// on body masks: docs/protocol.md gives the measurements).
inline constexpr MaskEncoding kDefaultMaskEncoding = MaskEncoding::kRle;

// SilhouetteMessage::flags bits.
inline constexpr std::uint32_t kFlagDark = 1u << 0;        // camera saw (almost) no light
inline constexpr std::uint32_t kFlagIncomplete = 1u << 1;  // frame arrived damaged or partial
inline constexpr std::uint32_t kFlagSynthetic = 1u << 2;   // from the simulator

// Topic "sil": one camera frame's silhouette.
struct SilhouetteMessage {
  Envelope envelope;
  int camera = 0;           // camera index in the rig's calibration
  std::string camera_name;  // <= kMaxNameBytes
  FrameStamp stamp;
  cv::Mat mask;           // CV_8UC1, 0 background / 255 foreground, <= kMaxImageSide a side
  Bytes preview_jpeg;     // optional downscaled colour frame (JPEG), empty if none
  int preview_width = 0;  // size of that JPEG's image; 0 if none
  int preview_height = 0;
  std::uint32_t flags = 0;  // kFlag* bits
};

// Topic "pose": the tracked skeleton of one frame set.
struct PoseMessage {
  Envelope envelope;
  FrameStamp stamp;
  std::vector<double> parameters;  // kNumPoseParameters, tracking/skeleton.h's order
  VerticesF vertices;              // #V x 3 posed template vertices (may be empty)
};

// Topic "scan": the deformed scan of one frame set.
struct ScanMessage {
  Envelope envelope;
  FrameStamp stamp;
  std::string scan_id;  // which scan (file name or id), <= kMaxNameBytes
  VerticesF vertices;   // #V x 3 deformed scan vertices
};

// Why a decoder dropped a message.
enum class DropReason {
  kWrongTopic,    // topic frame is not the decoder's
  kFrameCount,    // too few or too many frames
  kBadHeader,     // not a verifiable FlatBuffer with the "SNM1" identifier
  kWrongVersion,  // a major version this decoder does not know
  kWrongKind,     // a header of another message kind
  kLimits,        // a size, count or name over the limits, or negative
  kBadPayload,    // payload size or content does not match the header
};
inline constexpr int kNumDropReasons = 7;
std::string_view ToString(DropReason reason);

struct DecodeError {
  DropReason reason = DropReason::kBadHeader;
  std::string message;  // one line: what was wrong
};

// Counters for a subscriber: every message is either decoded or dropped for
// one reason.
struct DecodeStats {
  std::uint64_t decoded = 0;
  std::array<std::uint64_t, kNumDropReasons> dropped{};  // by DropReason

  void CountDecoded() { ++decoded; }
  void CountDropped(const DecodeError& error) { ++dropped[static_cast<int>(error.reason)]; }
  std::uint64_t Dropped(DropReason reason) const { return dropped[static_cast<int>(reason)]; }
  std::uint64_t TotalDropped() const;
  std::string Summary() const;  // "decoded 10, dropped 2 (bad-header 1, limits 1)"
};

// Encoders. Throw InputError when the message breaks the limits above or is
// malformed (mask not CV_8UC1 or empty, preview size given without a JPEG,
// wrong number of pose parameters, non-finite values). Any non-zero mask pixel
// is foreground.
WireMessage EncodeSilhouette(const SilhouetteMessage& message,
                             MaskEncoding encoding = kDefaultMaskEncoding);
WireMessage EncodePose(const PoseMessage& message);
WireMessage EncodeScan(const ScanMessage& message);

// Decoders: never throw, never crash. On failure return std::nullopt and, if
// `error` is given, fill it. The preview JPEG is checked for size and its
// start-of-image marker only; DecodePreview decodes it.
std::optional<SilhouetteMessage> DecodeSilhouette(const WireView& message,
                                                  DecodeError* error = nullptr);
std::optional<PoseMessage> DecodePose(const WireView& message, DecodeError* error = nullptr);
std::optional<ScanMessage> DecodeScan(const WireView& message, DecodeError* error = nullptr);

// Preview: `colour` (CV_8UC3 BGR) downscaled so that its longer side is at
// most `max_side` pixels (never upscaled), JPEG-encoded at `quality` (1..100),
// stored in `message` with its size. Throws InputError on bad arguments.
void SetPreview(const cv::Mat& colour, int max_side, int quality, SilhouetteMessage* message);
// The decoded preview (CV_8UC3 BGR); an empty Mat if there is none or it does
// not decode to the size the header announced.
cv::Mat DecodePreview(const SilhouetteMessage& message);

// Mask codecs (docs/protocol.md "Mask encodings").
//
// RLE: the mask in row-major order as alternating runs, background first,
// each run length an unsigned LEB128 varint (7 bits a byte, low bits first,
// high bit set on all but the last byte; at most 5 bytes; no over-long form:
// a last byte of 0 only in a 1-byte varint). Only the first run
// may be 0 (a mask that starts with foreground); the runs sum to exactly
// width x height; nothing follows the last run.
Bytes EncodeMaskRle(const cv::Mat& mask);  // CV_8UC1; non-zero is foreground
// PNG: an 8-bit greyscale PNG (core/image_codec.h), 0/255.
Bytes EncodeMaskPng(const cv::Mat& mask);
// Both return false (and say why) unless `data` is a valid encoding of a
// width x height mask; `mask` then is CV_8UC1 0/255 of exactly that size.
// Dimensions must be in 1..kMaxImageSide.
bool DecodeMaskRle(ByteView data, int width, int height, cv::Mat* mask, std::string* why);
bool DecodeMaskPng(ByteView data, int width, int height, cv::Mat* mask, std::string* why);

}  // namespace scanimate::net
