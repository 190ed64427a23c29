// Wire messages: FlatBuffer headers (core/schema/messages.fbs, generated into
// the build tree as messages_generated.h) plus raw payload frames.
#include "scanimate/net/wire.h"

#include <bit>
#include <cmath>
#include <cstring>
#include <exception>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "messages_generated.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"

namespace scanimate::net {

static_assert(std::endian::native == std::endian::little,
              "payloads are sent as little-endian float32: add byte swapping for this CPU");

namespace {

namespace fb = scanimate::net::fb;

constexpr char kIdentifier[] = "SNM1";
constexpr std::size_t kMaxHeaderBytes = 64u << 10;

// ---------------------------------------------------------------- encoding

Bytes Finish(flatbuffers::FlatBufferBuilder& builder) {
  const std::uint8_t* data = builder.GetBufferPointer();
  return Bytes(data, data + builder.GetSize());
}

void CheckName(const std::string& name, const char* what) {
  if (name.size() > kMaxNameBytes)
    throw InputError(std::string("wire: ") + what + " is " + std::to_string(name.size()) +
                     " bytes, over the limit of " + std::to_string(kMaxNameBytes));
}

flatbuffers::Offset<fb::Envelope> BuildEnvelope(flatbuffers::FlatBufferBuilder& builder,
                                                const Envelope& envelope, fb::MessageKind kind) {
  CheckName(envelope.sender, "sender");
  const auto sender = builder.CreateString(envelope.sender);
  return fb::CreateEnvelope(builder, kVersionMajor, kVersionMinor, kind, sender, envelope.sequence);
}

fb::Stamp ToFlatBuffer(const FrameStamp& stamp) {
  return fb::Stamp(stamp.frame_index, stamp.device_timestamp_ns, stamp.host_timestamp_ns);
}

Bytes VertexFrame(const VerticesF& vertices) {
  if (vertices.rows() > static_cast<Eigen::Index>(kMaxVertices))
    throw InputError("wire: " + std::to_string(vertices.rows()) + " vertices, over the limit of " +
                     std::to_string(kMaxVertices));
  if (!vertices.allFinite()) throw InputError("wire: a vertex is not finite");
  Bytes frame(static_cast<std::size_t>(vertices.size()) * sizeof(float));
  if (!frame.empty()) std::memcpy(frame.data(), vertices.data(), frame.size());
  return frame;
}

// ---------------------------------------------------------------- decoding

bool Fail(DecodeError* error, DropReason reason, std::string message) {
  if (error) {
    error->reason = reason;
    error->message = std::move(message);
  }
  return false;
}

// The header frame copied into 8-byte aligned storage (the FlatBuffer reads
// scalars in place), verified as a Head, version and kind checked, then as
// `Header`. Returns null (error filled) on failure.
template <class Header>
const Header* VerifyHeader(const WireView& message, std::string_view topic, fb::MessageKind kind,
                           std::vector<std::uint64_t>* storage, DecodeError* error) {
  if (message.topic != topic) {
    Fail(error, DropReason::kWrongTopic,
         "topic is \"" + std::string(message.topic.substr(0, 32)) + "\", not \"" +
             std::string(topic) + "\"");
    return nullptr;
  }
  if (message.frames.empty()) {
    Fail(error, DropReason::kFrameCount, "no header frame");
    return nullptr;
  }
  const ByteView frame = message.frames[0];
  if (frame.size() > kMaxHeaderBytes) {
    Fail(error, DropReason::kLimits,
         "header of " + std::to_string(frame.size()) + " bytes, over the limit of " +
             std::to_string(kMaxHeaderBytes));
    return nullptr;
  }
  if (frame.size() < 8 || !flatbuffers::BufferHasIdentifier(frame.data(), kIdentifier)) {
    Fail(error, DropReason::kBadHeader, "not a scanimate header (no \"SNM1\" identifier)");
    return nullptr;
  }
  storage->assign((frame.size() + 7) / 8, 0);
  std::memcpy(storage->data(), frame.data(), frame.size());
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(storage->data());
  {
    flatbuffers::Verifier verifier(bytes, frame.size());
    if (!verifier.VerifyBuffer<fb::Head>(kIdentifier)) {
      Fail(error, DropReason::kBadHeader, "header does not verify as a FlatBuffer");
      return nullptr;
    }
  }
  const fb::Envelope* envelope = flatbuffers::GetRoot<fb::Head>(bytes)->envelope();
  if (envelope->version_major() != kVersionMajor) {
    Fail(error, DropReason::kWrongVersion,
         "protocol version " + std::to_string(envelope->version_major()) + "." +
             std::to_string(envelope->version_minor()) + ", this decoder reads " +
             std::to_string(kVersionMajor) + ".x");
    return nullptr;
  }
  if (envelope->kind() != kind) {
    Fail(error, DropReason::kWrongKind,
         std::string("header of a ") + fb::EnumNameMessageKind(envelope->kind()) +
             " message, expected " + fb::EnumNameMessageKind(kind));
    return nullptr;
  }
  flatbuffers::Verifier verifier(bytes, frame.size());
  if (!verifier.VerifyBuffer<Header>(kIdentifier)) {
    Fail(error, DropReason::kBadHeader, "header does not verify as a FlatBuffer");
    return nullptr;
  }
  const Header* header = flatbuffers::GetRoot<Header>(bytes);
  if (envelope->sender() && envelope->sender()->size() > kMaxNameBytes) {
    Fail(error, DropReason::kLimits, "sender name over the limit");
    return nullptr;
  }
  return header;
}

Envelope FromFlatBuffer(const fb::Envelope& envelope) {
  Envelope out;
  if (envelope.sender()) out.sender = envelope.sender()->str();
  out.sequence = envelope.sequence();
  out.version_minor = envelope.version_minor();
  return out;
}

FrameStamp FromFlatBuffer(const fb::Stamp& stamp) {
  FrameStamp out;
  out.frame_index = stamp.frame_index();
  out.device_timestamp_ns = stamp.device_timestamp_ns();
  out.host_timestamp_ns = stamp.host_timestamp_ns();
  return out;
}

bool DecodeVertices(ByteView frame, std::uint32_t vertex_count, VerticesF* vertices,
                    DecodeError* error) {
  if (vertex_count > kMaxVertices)
    return Fail(error, DropReason::kLimits,
                std::to_string(vertex_count) + " vertices, over the limit of " +
                    std::to_string(kMaxVertices));
  const std::size_t expected = std::size_t{vertex_count} * 3 * sizeof(float);
  if (frame.size() != expected)
    return Fail(error, DropReason::kBadPayload,
                "vertex frame of " + std::to_string(frame.size()) + " bytes, expected " +
                    std::to_string(expected) + " for " + std::to_string(vertex_count) +
                    " vertices");
  vertices->resize(vertex_count, 3);
  if (expected > 0) std::memcpy(vertices->data(), frame.data(), expected);
  if (!vertices->allFinite()) return Fail(error, DropReason::kBadPayload, "a vertex is not finite");
  return true;
}

}  // namespace

// -------------------------------------------------------------------- API

std::size_t WireMessage::ByteSize() const {
  std::size_t total = topic.size();
  for (const Bytes& frame : frames) total += frame.size();
  return total;
}

WireView View(const WireMessage& message) {
  WireView view;
  view.topic = message.topic;
  view.frames.reserve(message.frames.size());
  for (const Bytes& frame : message.frames) view.frames.emplace_back(frame.data(), frame.size());
  return view;
}

std::string_view ToString(DropReason reason) {
  switch (reason) {
    case DropReason::kWrongTopic:
      return "wrong-topic";
    case DropReason::kFrameCount:
      return "frame-count";
    case DropReason::kBadHeader:
      return "bad-header";
    case DropReason::kWrongVersion:
      return "wrong-version";
    case DropReason::kWrongKind:
      return "wrong-kind";
    case DropReason::kLimits:
      return "limits";
    case DropReason::kBadPayload:
      return "bad-payload";
  }
  return "unknown";
}

std::uint64_t DecodeStats::TotalDropped() const {
  std::uint64_t total = 0;
  for (std::uint64_t count : dropped) total += count;
  return total;
}

std::string DecodeStats::Summary() const {
  std::string out =
      "decoded " + std::to_string(decoded) + ", dropped " + std::to_string(TotalDropped());
  std::string reasons;
  for (int i = 0; i < kNumDropReasons; ++i) {
    if (dropped[i] == 0) continue;
    if (!reasons.empty()) reasons += ", ";
    reasons += std::string(ToString(static_cast<DropReason>(i))) + " " + std::to_string(dropped[i]);
  }
  if (!reasons.empty()) out += " (" + reasons + ")";
  return out;
}

WireMessage EncodeSilhouette(const SilhouetteMessage& message, MaskEncoding encoding) {
  if (message.camera < 0) throw InputError("wire: negative camera index");
  CheckName(message.camera_name, "camera name");
  const bool has_preview = !message.preview_jpeg.empty();
  if (has_preview) {
    if (message.preview_width < 1 || message.preview_height < 1 ||
        message.preview_width > kMaxImageSide || message.preview_height > kMaxImageSide)
      throw InputError("wire: preview size " + std::to_string(message.preview_width) + "x" +
                       std::to_string(message.preview_height) + " outside 1.." +
                       std::to_string(kMaxImageSide));
    if (message.preview_jpeg.size() > kMaxPreviewBytes)
      throw InputError("wire: preview JPEG over the limit of " + std::to_string(kMaxPreviewBytes) +
                       " bytes");
  } else if (message.preview_width != 0 || message.preview_height != 0) {
    throw InputError("wire: preview size given without a preview JPEG");
  }
  Bytes mask =
      encoding == MaskEncoding::kPng ? EncodeMaskPng(message.mask) : EncodeMaskRle(message.mask);

  flatbuffers::FlatBufferBuilder builder(256);
  const auto envelope = BuildEnvelope(builder, message.envelope, fb::MessageKind::Silhouette);
  const auto name = builder.CreateString(message.camera_name);
  const fb::Stamp stamp = ToFlatBuffer(message.stamp);
  fb::SilhouetteHeaderBuilder header(builder);
  header.add_envelope(envelope);
  header.add_camera(message.camera);
  header.add_camera_name(name);
  header.add_stamp(&stamp);
  header.add_width(message.mask.cols);
  header.add_height(message.mask.rows);
  header.add_mask_encoding(encoding == MaskEncoding::kPng ? fb::MaskEncoding::Png
                                                          : fb::MaskEncoding::Rle);
  header.add_mask_bytes(static_cast<std::uint32_t>(mask.size()));
  header.add_preview_width(has_preview ? message.preview_width : 0);
  header.add_preview_height(has_preview ? message.preview_height : 0);
  header.add_preview_bytes(static_cast<std::uint32_t>(message.preview_jpeg.size()));
  header.add_flags(message.flags);
  builder.Finish(header.Finish(), kIdentifier);

  WireMessage out;
  out.topic = std::string(kSilhouetteTopic);
  out.frames.push_back(Finish(builder));
  out.frames.push_back(std::move(mask));
  if (has_preview) out.frames.push_back(message.preview_jpeg);
  return out;
}

std::optional<SilhouetteMessage> DecodeSilhouette(const WireView& message, DecodeError* error) {
  std::vector<std::uint64_t> storage;
  const fb::SilhouetteHeader* header = VerifyHeader<fb::SilhouetteHeader>(
      message, kSilhouetteTopic, fb::MessageKind::Silhouette, &storage, error);
  if (!header) return std::nullopt;
  const int width = header->width(), height = header->height();
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide) {
    Fail(error, DropReason::kLimits,
         "mask size " + std::to_string(width) + "x" + std::to_string(height) + " outside 1.." +
             std::to_string(kMaxImageSide));
    return std::nullopt;
  }
  if (header->camera() < 0) {
    Fail(error, DropReason::kLimits, "negative camera index");
    return std::nullopt;
  }
  if (header->camera_name() && header->camera_name()->size() > kMaxNameBytes) {
    Fail(error, DropReason::kLimits, "camera name over the limit");
    return std::nullopt;
  }
  const std::uint32_t preview_bytes = header->preview_bytes();
  const std::size_t expected_frames = preview_bytes > 0 ? 3 : 2;
  if (message.frames.size() != expected_frames) {
    Fail(error, DropReason::kFrameCount,
         std::to_string(message.frames.size()) + " frames after the topic, expected " +
             std::to_string(expected_frames));
    return std::nullopt;
  }
  const ByteView mask_frame = message.frames[1];
  if (mask_frame.size() != header->mask_bytes()) {
    Fail(error, DropReason::kBadPayload,
         "mask frame of " + std::to_string(mask_frame.size()) + " bytes, the header says " +
             std::to_string(header->mask_bytes()));
    return std::nullopt;
  }

  SilhouetteMessage out;
  if (preview_bytes > 0) {
    const int preview_width = header->preview_width(), preview_height = header->preview_height();
    if (preview_width < 1 || preview_height < 1 || preview_width > kMaxImageSide ||
        preview_height > kMaxImageSide || preview_bytes > kMaxPreviewBytes) {
      Fail(error, DropReason::kLimits, "preview size or bytes outside the limits");
      return std::nullopt;
    }
    const ByteView jpeg = message.frames[2];
    if (jpeg.size() != preview_bytes) {
      Fail(error, DropReason::kBadPayload,
           "preview frame of " + std::to_string(jpeg.size()) + " bytes, the header says " +
               std::to_string(preview_bytes));
      return std::nullopt;
    }
    if (jpeg.size() < 3 || jpeg[0] != 0xff || jpeg[1] != 0xd8 || jpeg[2] != 0xff) {
      Fail(error, DropReason::kBadPayload, "preview frame is not a JPEG");
      return std::nullopt;
    }
    out.preview_jpeg.assign(jpeg.begin(), jpeg.end());
    out.preview_width = preview_width;
    out.preview_height = preview_height;
  } else if (header->preview_width() != 0 || header->preview_height() != 0) {
    Fail(error, DropReason::kBadPayload, "preview size given without preview bytes");
    return std::nullopt;
  }

  std::string why;
  bool decoded = false;
  switch (header->mask_encoding()) {
    case fb::MaskEncoding::Rle:
      decoded = DecodeMaskRle(mask_frame, width, height, &out.mask, &why);
      break;
    case fb::MaskEncoding::Png:
      decoded = DecodeMaskPng(mask_frame, width, height, &out.mask, &why);
      break;
    default:
      Fail(error, DropReason::kBadHeader,
           "unknown mask encoding " + std::to_string(static_cast<int>(header->mask_encoding())));
      return std::nullopt;
  }
  if (!decoded) {
    Fail(error, DropReason::kBadPayload, why);
    return std::nullopt;
  }
  out.envelope = FromFlatBuffer(*header->envelope());
  out.camera = header->camera();
  if (header->camera_name()) out.camera_name = header->camera_name()->str();
  out.stamp = FromFlatBuffer(*header->stamp());
  out.flags = header->flags();
  return out;
}

WireMessage EncodePose(const PoseMessage& message) {
  if (message.parameters.size() != static_cast<std::size_t>(kNumPoseParameters))
    throw InputError("wire: " + std::to_string(message.parameters.size()) +
                     " pose parameters, expected " + std::to_string(kNumPoseParameters));
  for (double value : message.parameters)
    if (!std::isfinite(value)) throw InputError("wire: a pose parameter is not finite");
  Bytes vertices = VertexFrame(message.vertices);
  flatbuffers::FlatBufferBuilder builder(512);
  const auto envelope = BuildEnvelope(builder, message.envelope, fb::MessageKind::Pose);
  const auto parameters = builder.CreateVector(message.parameters);
  const fb::Stamp stamp = ToFlatBuffer(message.stamp);
  builder.Finish(fb::CreatePoseHeader(builder, envelope, &stamp, parameters,
                                      static_cast<std::uint32_t>(message.vertices.rows())),
                 kIdentifier);
  WireMessage out;
  out.topic = std::string(kPoseTopic);
  out.frames.push_back(Finish(builder));
  out.frames.push_back(std::move(vertices));
  return out;
}

std::optional<PoseMessage> DecodePose(const WireView& message, DecodeError* error) {
  std::vector<std::uint64_t> storage;
  const fb::PoseHeader* header =
      VerifyHeader<fb::PoseHeader>(message, kPoseTopic, fb::MessageKind::Pose, &storage, error);
  if (!header) return std::nullopt;
  if (message.frames.size() != 2) {
    Fail(error, DropReason::kFrameCount,
         std::to_string(message.frames.size()) + " frames after the topic, expected 2");
    return std::nullopt;
  }
  const auto* parameters = header->parameters();
  if (!parameters ||
      parameters->size() != static_cast<flatbuffers::uoffset_t>(kNumPoseParameters)) {
    Fail(error, DropReason::kLimits,
         std::to_string(parameters ? parameters->size() : 0) + " pose parameters, expected " +
             std::to_string(kNumPoseParameters));
    return std::nullopt;
  }
  PoseMessage out;
  // Copied bytewise: the verifier checks a vector's offset alignment, not its
  // elements', and a hostile header may place the doubles 4-byte aligned.
  out.parameters.resize(parameters->size());
  std::memcpy(out.parameters.data(), parameters->Data(), parameters->size() * sizeof(double));
  for (double value : out.parameters) {
    if (!std::isfinite(value)) {
      Fail(error, DropReason::kLimits, "a pose parameter is not finite");
      return std::nullopt;
    }
  }
  if (!DecodeVertices(message.frames[1], header->vertex_count(), &out.vertices, error))
    return std::nullopt;
  out.envelope = FromFlatBuffer(*header->envelope());
  out.stamp = FromFlatBuffer(*header->stamp());
  return out;
}

WireMessage EncodeScan(const ScanMessage& message) {
  CheckName(message.scan_id, "scan id");
  Bytes vertices = VertexFrame(message.vertices);
  flatbuffers::FlatBufferBuilder builder(256);
  const auto envelope = BuildEnvelope(builder, message.envelope, fb::MessageKind::Scan);
  const auto scan_id = builder.CreateString(message.scan_id);
  const fb::Stamp stamp = ToFlatBuffer(message.stamp);
  builder.Finish(fb::CreateScanHeader(builder, envelope, &stamp,
                                      static_cast<std::uint32_t>(message.vertices.rows()), scan_id),
                 kIdentifier);
  WireMessage out;
  out.topic = std::string(kScanTopic);
  out.frames.push_back(Finish(builder));
  out.frames.push_back(std::move(vertices));
  return out;
}

std::optional<ScanMessage> DecodeScan(const WireView& message, DecodeError* error) {
  std::vector<std::uint64_t> storage;
  const fb::ScanHeader* header =
      VerifyHeader<fb::ScanHeader>(message, kScanTopic, fb::MessageKind::Scan, &storage, error);
  if (!header) return std::nullopt;
  if (message.frames.size() != 2) {
    Fail(error, DropReason::kFrameCount,
         std::to_string(message.frames.size()) + " frames after the topic, expected 2");
    return std::nullopt;
  }
  if (header->scan_id() && header->scan_id()->size() > kMaxNameBytes) {
    Fail(error, DropReason::kLimits, "scan id over the limit");
    return std::nullopt;
  }
  ScanMessage out;
  if (!DecodeVertices(message.frames[1], header->vertex_count(), &out.vertices, error))
    return std::nullopt;
  out.envelope = FromFlatBuffer(*header->envelope());
  out.stamp = FromFlatBuffer(*header->stamp());
  if (header->scan_id()) out.scan_id = header->scan_id()->str();
  return out;
}

void SetPreview(const cv::Mat& colour, int max_side, int quality, SilhouetteMessage* message) {
  if (colour.empty() || colour.type() != CV_8UC3)
    throw InputError("wire: a preview must be a non-empty CV_8UC3 image");
  if (max_side < 1 || max_side > kMaxImageSide)
    throw InputError("wire: preview max_side " + std::to_string(max_side) + " outside 1.." +
                     std::to_string(kMaxImageSide));
  if (quality < 1 || quality > 100)
    throw InputError("wire: JPEG quality " + std::to_string(quality) + " outside 1..100");
  cv::Mat small = colour;
  const int longer = std::max(colour.cols, colour.rows);
  if (longer > max_side) {
    const double scale = static_cast<double>(max_side) / longer;
    const cv::Size size(std::max(1, static_cast<int>(std::lround(colour.cols * scale))),
                        std::max(1, static_cast<int>(std::lround(colour.rows * scale))));
    cv::resize(colour, small, size, 0, 0, cv::INTER_AREA);
  }
  message->preview_jpeg = EncodeJpeg(small, quality);
  message->preview_width = small.cols;
  message->preview_height = small.rows;
}

cv::Mat DecodePreview(const SilhouetteMessage& message) {
  if (message.preview_jpeg.empty() || message.preview_jpeg.size() > kMaxPreviewBytes) return {};
  const cv::Mat decoded = DecodeImageBytes(message.preview_jpeg, ImageColour::kBgr);
  if (decoded.cols != message.preview_width || decoded.rows != message.preview_height) return {};
  return decoded;
}

}  // namespace scanimate::net
