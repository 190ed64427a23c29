// v4l2:///dev/videoN: V4L2 capture devices through memory-mapped streaming.
// Negotiation is in negotiation.cc (pure, unit-tested); this file only
// talks to the driver.
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <mutex>
#include <thread>

#include "backends.h"
#include "scanimate/acquisition/negotiation.h"
#include "scanimate/core/error.h"

namespace scanimate::acquisition::internal {
namespace {

int Ioctl(int fd, unsigned long request, void* argument) {
  int result;
  do {
    result = ioctl(fd, request, argument);
  } while (result == -1 && errno == EINTR);
  return result;
}

std::vector<V4l2FormatDescription> EnumerateFormats(int fd) {
  std::vector<V4l2FormatDescription> formats;
  for (unsigned i = 0;; ++i) {
    v4l2_fmtdesc description{};
    description.index = i;
    description.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Ioctl(fd, VIDIOC_ENUM_FMT, &description) != 0) break;
    V4l2FormatDescription format;
    format.fourcc = description.pixelformat;
    for (unsigned k = 0;; ++k) {
      v4l2_frmsizeenum size{};
      size.index = k;
      size.pixel_format = description.pixelformat;
      if (Ioctl(fd, VIDIOC_ENUM_FRAMESIZES, &size) != 0) break;
      if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
        format.sizes.push_back(
            {static_cast<int>(size.discrete.width), static_cast<int>(size.discrete.height)});
      } else {
        format.min_width = static_cast<int>(size.stepwise.min_width);
        format.max_width = static_cast<int>(size.stepwise.max_width);
        format.step_width = static_cast<int>(size.stepwise.step_width);
        format.min_height = static_cast<int>(size.stepwise.min_height);
        format.max_height = static_cast<int>(size.stepwise.max_height);
        format.step_height = static_cast<int>(size.stepwise.step_height);
        break;
      }
    }
    formats.push_back(format);
  }
  return formats;
}

std::vector<double> EnumerateRates(int fd, const V4l2Choice& choice) {
  std::vector<double> rates;
  for (unsigned i = 0;; ++i) {
    v4l2_frmivalenum interval{};
    interval.index = i;
    interval.pixel_format = choice.fourcc;
    interval.width = static_cast<unsigned>(choice.size.width);
    interval.height = static_cast<unsigned>(choice.size.height);
    if (Ioctl(fd, VIDIOC_ENUM_FRAMEINTERVALS, &interval) != 0) break;
    if (interval.type != V4L2_FRMIVAL_TYPE_DISCRETE) break;
    if (interval.discrete.numerator > 0) {
      rates.push_back(static_cast<double>(interval.discrete.denominator) /
                      interval.discrete.numerator);
    }
  }
  return rates;
}

class V4l2Camera final : public HardwareCameraSource {
 public:
  V4l2Camera(const CameraUri& uri, int camera_index)
      : HardwareCameraSource(uri, camera_index), path_(uri.target) {
    std::string why;
    if (!OpenDevice(&why)) throw InputError(uri.text + ": no camera found (" + why + ")");
  }
  ~V4l2Camera() override { Shutdown(); }

 private:
  void CheckSettings(SettingsResult* result) override {
    if (settings().exposure_us || settings().gain_db) {
      result->Adjust("exposure and gain are left to the V4L2 driver's controls");
    }
    if (settings().trigger != TriggerMode::kFreeRun) result->Refuse("V4L2 devices run free only");
    if (settings().ptp) result->Adjust("ptp: V4L2 devices have no IEEE 1588 clock");
  }

  bool device_open() const override { return fd_ >= 0; }
  bool streaming() const override { return streaming_; }
  void ApplySettings(SettingsResult* result) override { Negotiate(result); }

  Wait WaitForFrame(Clock::time_point until, CameraFrame* frame, std::string* why) override {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
    pollfd descriptor{fd_, POLLIN, 0};
    const int ready =
        poll(&descriptor, 1, static_cast<int>(std::max<std::int64_t>(0, left.count())));
    if (ready < 0 && errno == EINTR) return Wait::kNothing;
    if (ready < 0 || (descriptor.revents & (POLLERR | POLLHUP | POLLNVAL))) {
      *why = std::string("device error: ") + std::strerror(errno);
      return Wait::kLost;
    }
    if (ready == 0) return Wait::kNothing;
    v4l2_buffer buffer{};
    buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buffer.memory = V4L2_MEMORY_MMAP;
    if (Ioctl(fd_, VIDIOC_DQBUF, &buffer) != 0) {
      if (errno == EAGAIN) return Wait::kNothing;
      *why = std::string("VIDIOC_DQBUF: ") + std::strerror(errno);
      return Wait::kLost;
    }
    cv::Mat image;  // decoded into its own pixels: the buffer goes back to the driver
    if (buffer.index < maps_.size() && !(buffer.flags & V4L2_BUF_FLAG_ERROR)) {
      image = DecodeFrame(choice_.raw, maps_[buffer.index].first, buffer.bytesused,
                          choice_.size.width, choice_.size.height,
                          choice_.raw == RawFormat::kMjpeg ? 0 : static_cast<int>(bytes_per_line_));
    }
    const std::int64_t sequence = buffer.sequence;
    const std::int64_t device_ns =
        static_cast<std::int64_t>(buffer.timestamp.tv_sec) * 1000000000LL +
        static_cast<std::int64_t>(buffer.timestamp.tv_usec) * 1000LL;
    Ioctl(fd_, VIDIOC_QBUF, &buffer);
    std::lock_guard lock(mutex_);
    if (image.empty()) {
      ++statistics_.incomplete;
      return Wait::kSkipped;
    }
    RecordFrameLocked(
        have_sequence_ && sequence > last_sequence_ + 1 ? sequence - last_sequence_ - 1 : 0);
    have_sequence_ = true;
    last_sequence_ = sequence;
    frame->camera = camera_index();
    frame->stamp.frame_index = next_index_++;
    frame->stamp.device_timestamp_ns = device_ns;  // the driver's CLOCK_MONOTONIC stamp
    frame->stamp.host_timestamp_ns = HostNowNs();
    frame->format = image.channels() == 1 ? PixelFormat::kMono8 : PixelFormat::kBgr8;
    frame->image = std::move(image);
    return Wait::kFrame;
  }

  bool OpenDevice(std::string* why) override {
    if (!std::filesystem::exists(path_)) {
      *why = "no such device";
      return false;
    }
    fd_ = open(path_.c_str(), O_RDWR | O_NONBLOCK);
    if (fd_ < 0) {
      *why = std::strerror(errno);
      return false;
    }
    v4l2_capability capability{};
    if (Ioctl(fd_, VIDIOC_QUERYCAP, &capability) != 0) {
      *why = std::string("VIDIOC_QUERYCAP: ") + std::strerror(errno);
      CloseDevice(false);
      return false;
    }
    const std::uint32_t caps = (capability.capabilities & V4L2_CAP_DEVICE_CAPS)
                                   ? capability.device_caps
                                   : capability.capabilities;
    if (!(caps & V4L2_CAP_VIDEO_CAPTURE) || !(caps & V4L2_CAP_STREAMING)) {
      *why = "not a streaming video capture device";
      CloseDevice(false);
      return false;
    }
    return true;
  }

  void CloseDevice(bool /*lost*/) override {
    StopStream();
    if (fd_ >= 0) close(fd_);
    fd_ = -1;
    negotiated_ = false;
  }

  void Negotiate(SettingsResult* result) {
    std::optional<FrameSize> requested;
    if (settings().width) requested = FrameSize{*settings().width, *settings().height};
    const auto choice = NegotiateV4l2Format(EnumerateFormats(fd_), requested, result);
    if (!choice) return;
    v4l2_format format{};
    format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    format.fmt.pix.width = static_cast<unsigned>(choice->size.width);
    format.fmt.pix.height = static_cast<unsigned>(choice->size.height);
    format.fmt.pix.pixelformat = choice->fourcc;
    format.fmt.pix.field = V4L2_FIELD_NONE;
    if (Ioctl(fd_, VIDIOC_S_FMT, &format) != 0) {
      result->Refuse(std::string("VIDIOC_S_FMT: ") + std::strerror(errno));
      return;
    }
    Ioctl(fd_, VIDIOC_G_FMT, &format);
    const auto reply = CheckV4l2Reply(
        *choice, format.fmt.pix.pixelformat,
        {static_cast<int>(format.fmt.pix.width), static_cast<int>(format.fmt.pix.height)}, result);
    if (!reply) return;
    choice_ = *reply;
    bytes_per_line_ = format.fmt.pix.bytesperline;
    negotiated_ = true;
    std::lock_guard lock(mutex_);
    applied_ = settings();
    applied_.width = choice_.size.width;
    applied_.height = choice_.size.height;
    applied_.pixel_format = V4l2FourccName(choice_.fourcc);
    if (settings().frame_rate) {
      const double rate =
          NegotiateFrameRate(EnumerateRates(fd_, choice_), *settings().frame_rate, result);
      v4l2_streamparm parameters{};
      parameters.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      parameters.parm.capture.timeperframe.numerator = 1000;
      parameters.parm.capture.timeperframe.denominator =
          static_cast<unsigned>(std::lround(rate * 1000));
      if (Ioctl(fd_, VIDIOC_S_PARM, &parameters) == 0 &&
          parameters.parm.capture.timeperframe.numerator > 0) {
        applied_.frame_rate =
            static_cast<double>(parameters.parm.capture.timeperframe.denominator) /
            parameters.parm.capture.timeperframe.numerator;
      } else {
        result->Adjust("the driver does not set the frame rate (VIDIOC_S_PARM)");
        applied_.frame_rate.reset();
      }
    }
  }

  bool StartStream(std::string* why) override {
    if (!negotiated_) {
      SettingsResult result;
      Negotiate(&result);
      if (!negotiated_) {
        *why = result.Summary();
        return false;
      }
    }
    v4l2_requestbuffers request{};
    request.count = static_cast<unsigned>(settings().num_buffers);
    request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    request.memory = V4L2_MEMORY_MMAP;
    if (Ioctl(fd_, VIDIOC_REQBUFS, &request) != 0 || request.count < 2) {
      *why = std::string("VIDIOC_REQBUFS: ") + std::strerror(errno);
      return false;
    }
    for (unsigned i = 0; i < request.count; ++i) {
      v4l2_buffer buffer{};
      buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      buffer.memory = V4L2_MEMORY_MMAP;
      buffer.index = i;
      if (Ioctl(fd_, VIDIOC_QUERYBUF, &buffer) != 0) {
        *why = std::string("VIDIOC_QUERYBUF: ") + std::strerror(errno);
        Unmap();
        return false;
      }
      void* data =
          mmap(nullptr, buffer.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, buffer.m.offset);
      if (data == MAP_FAILED) {
        *why = std::string("mmap: ") + std::strerror(errno);
        Unmap();
        return false;
      }
      maps_.emplace_back(data, buffer.length);
      Ioctl(fd_, VIDIOC_QBUF, &buffer);
    }
    v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (Ioctl(fd_, VIDIOC_STREAMON, &type) != 0) {
      *why = std::string("VIDIOC_STREAMON: ") + std::strerror(errno);
      Unmap();
      return false;
    }
    streaming_ = true;
    have_sequence_ = false;
    return true;
  }

  void StopStream() override {
    if (streaming_ && fd_ >= 0) {
      v4l2_buf_type type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      Ioctl(fd_, VIDIOC_STREAMOFF, &type);
    }
    streaming_ = false;
    Unmap();
  }

  void Unmap() {
    for (auto& [data, length] : maps_) munmap(data, length);
    maps_.clear();
  }

  const std::string path_;
  int fd_ = -1;
  bool streaming_ = false;
  bool negotiated_ = false;
  V4l2Choice choice_;
  std::uint32_t bytes_per_line_ = 0;
  std::vector<std::pair<void*, std::size_t>> maps_;
  bool have_sequence_ = false;
  std::int64_t last_sequence_ = 0;
  std::int64_t next_index_ = 0;
};

}  // namespace

std::unique_ptr<CameraSource> OpenV4l2Camera(const CameraUri& uri, int camera_index) {
  if (uri.target.empty() || uri.target.front() != '/') {
    throw InputError(uri.text + ": expected v4l2:///dev/videoN");
  }
  return std::make_unique<V4l2Camera>(uri, camera_index);
}

std::vector<std::string> DiscoverV4l2Cameras() {
  std::vector<std::string> uris;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator("/dev", error)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("video", 0) != 0) continue;
    const int fd = open(entry.path().c_str(), O_RDWR | O_NONBLOCK);
    if (fd < 0) continue;
    v4l2_capability capability{};
    if (Ioctl(fd, VIDIOC_QUERYCAP, &capability) == 0) {
      const std::uint32_t caps = (capability.capabilities & V4L2_CAP_DEVICE_CAPS)
                                     ? capability.device_caps
                                     : capability.capabilities;
      if ((caps & V4L2_CAP_VIDEO_CAPTURE) && (caps & V4L2_CAP_STREAMING)) {
        uris.push_back("v4l2://" + entry.path().string());
      }
    }
    close(fd);
  }
  std::sort(uris.begin(), uris.end());
  return uris;
}

}  // namespace scanimate::acquisition::internal
