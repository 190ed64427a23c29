// libcamera://CAMERA-ID: cameras behind libcamera (0.0.3 C++ API). One
// CameraManager per process (libcamera allows no more), started on first use.
#include <sys/mman.h>

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include <libcamera/libcamera.h>

#include "backends.h"
#include "scanimate/acquisition/negotiation.h"
#include "scanimate/core/error.h"

namespace scanimate::acquisition::internal {
namespace {

libcamera::CameraManager* Manager(std::string* why) {
  static std::mutex mutex;
  static std::unique_ptr<libcamera::CameraManager> manager;
  static std::string failure;
  std::lock_guard lock(mutex);
  if (!manager && failure.empty()) {
    auto candidate = std::make_unique<libcamera::CameraManager>();
    const int status = candidate->start();
    if (status != 0) {
      failure = "libcamera CameraManager::start failed (" + std::to_string(status) + ")";
    } else {
      manager = std::move(candidate);
    }
  }
  if (!manager && why) *why = failure;
  return manager.get();
}

class LibcameraCamera final : public HardwareCameraSource {
 public:
  LibcameraCamera(const CameraUri& uri, int camera_index)
      : HardwareCameraSource(uri, camera_index) {
    std::string why;
    if (!OpenDevice(&why)) throw InputError(uri.text + ": no camera found (" + why + ")");
  }
  ~LibcameraCamera() override { Shutdown(); }

 private:
  void CheckSettings(SettingsResult* result) override {
    if (settings().trigger != TriggerMode::kFreeRun) {
      result->Refuse("libcamera cameras run free only");
    }
    if (settings().ptp) result->Adjust("ptp: not available through libcamera");
  }

  bool device_open() const override { return camera_ != nullptr; }
  bool streaming() const override { return streaming_; }
  void ApplySettings(SettingsResult* result) override { ConfigureStream(result); }

  bool BeforeWait(std::string* why) override {
    if (!lost_.load()) return true;
    *why = "camera disconnected";
    return false;
  }

  Wait WaitForFrame(Clock::time_point until, CameraFrame* frame, std::string* why) override {
    libcamera::Request* request = nullptr;
    {
      std::unique_lock lock(queue_mutex_);
      if (!queue_ready_.wait_until(lock, until,
                                   [&] { return !completed_.empty() || lost_.load(); })) {
        return Wait::kNothing;
      }
      if (completed_.empty()) {
        *why = "camera disconnected";
        return Wait::kLost;
      }
      request = completed_.front();
      completed_.pop_front();
    }
    const bool delivered = Deliver(request, frame);
    request->reuse(libcamera::Request::ReuseBuffers);
    camera_->queueRequest(request);
    return delivered ? Wait::kFrame : Wait::kSkipped;
  }

  bool OpenDevice(std::string* why) override {
    libcamera::CameraManager* manager = Manager(why);
    if (manager == nullptr) return false;
    camera_ = manager->get(camera_uri().target);
    if (!camera_) {
      *why = manager->cameras().empty() ? "libcamera sees no cameras" : "no camera with that id";
      return false;
    }
    if (camera_->acquire() != 0) {
      *why = "the camera is in use";
      camera_.reset();
      return false;
    }
    lost_.store(false);
    camera_->disconnected.connect(this, &LibcameraCamera::OnDisconnected);
    camera_->requestCompleted.connect(this, &LibcameraCamera::OnRequestCompleted);
    return true;
  }

  void CloseDevice(bool /*lost*/) override {
    StopStream();
    mapped_.clear();
    configured_ = false;
    if (!camera_) return;
    camera_->requestCompleted.disconnect(this);
    camera_->disconnected.disconnect(this);
    camera_->release();
    camera_.reset();
  }

  void OnDisconnected() { lost_.store(true), queue_ready_.notify_all(); }
  void OnRequestCompleted(libcamera::Request* request) {
    if (request->status() == libcamera::Request::RequestCancelled) return;
    {
      std::lock_guard lock(queue_mutex_);
      completed_.push_back(request);
    }
    queue_ready_.notify_all();
  }

  void ConfigureStream(SettingsResult* result) {
    configured_ = false;
    config_ = camera_->generateConfiguration({libcamera::StreamRole::VideoRecording});
    if (!config_ || config_->empty()) {
      config_ = camera_->generateConfiguration({libcamera::StreamRole::Viewfinder});
    }
    if (!config_ || config_->empty()) {
      result->Refuse("libcamera generates no stream configuration for this camera");
      return;
    }
    libcamera::StreamConfiguration& stream = config_->at(0);
    std::vector<std::string> offered;
    for (const libcamera::PixelFormat& format : stream.formats().pixelformats()) {
      offered.push_back(format.toString());
    }
    const auto chosen = NegotiateLibcameraFormat(offered, result);
    if (!chosen) return;
    stream.pixelFormat = libcamera::PixelFormat::fromString(*chosen);
    std::optional<FrameSize> asked;
    if (settings().width) {
      asked = FrameSize{*settings().width, *settings().height};
      stream.size = libcamera::Size(static_cast<unsigned>(*settings().width),
                                    static_cast<unsigned>(*settings().height));
    }
    stream.bufferCount = static_cast<unsigned>(settings().num_buffers);
    if (config_->validate() == libcamera::CameraConfiguration::Invalid) {
      result->Refuse("libcamera rejects the configuration " + stream.toString());
      return;
    }
    CheckLibcameraValidation(
        *chosen, asked, stream.pixelFormat.toString(),
        {static_cast<int>(stream.size.width), static_cast<int>(stream.size.height)}, result);
    const auto raw = RawFormatOfLibcamera(stream.pixelFormat.toString());
    if (!raw) {
      result->Refuse("libcamera chose " + stream.pixelFormat.toString() +
                     ", which cannot be decoded");
      return;
    }
    if (camera_->configure(config_.get()) != 0) {
      result->Refuse("Camera::configure failed");
      return;
    }
    raw_ = *raw;
    width_ = static_cast<int>(stream.size.width);
    height_ = static_cast<int>(stream.size.height);
    stride_ = static_cast<int>(stream.stride);
    configured_ = true;
    std::lock_guard lock(mutex_);
    applied_ = settings();
    applied_.width = width_;
    applied_.height = height_;
    applied_.pixel_format = stream.pixelFormat.toString();
  }

  bool StartStream(std::string* why) override {
    if (!configured_) {
      SettingsResult result;
      ConfigureStream(&result);
      if (!configured_) {
        *why = result.Summary();
        return false;
      }
    }
    libcamera::Stream* stream = config_->at(0).stream();
    allocator_ = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
    if (allocator_->allocate(stream) < 0) {
      *why = "FrameBufferAllocator::allocate failed";
      return false;
    }
    for (const auto& buffer : allocator_->buffers(stream)) {
      auto request = camera_->createRequest();
      if (!request || request->addBuffer(stream, buffer.get()) != 0) {
        *why = "cannot create a request";
        return false;
      }
      requests_.push_back(std::move(request));
    }
    if (camera_->start() != 0) {
      *why = "Camera::start failed";
      return false;
    }
    for (auto& request : requests_) camera_->queueRequest(request.get());
    streaming_ = true;
    return true;
  }

  void StopStream() override {
    if (streaming_ && camera_) camera_->stop();
    streaming_ = false;
    {
      std::lock_guard lock(queue_mutex_);
      completed_.clear();
    }
    requests_.clear();
    for (auto& [data, length] : maps_) munmap(data, length);
    maps_.clear();
    allocator_.reset();
  }

  bool Deliver(libcamera::Request* request, CameraFrame* frame) {
    std::lock_guard lock(mutex_);
    if (request->status() != libcamera::Request::RequestComplete || request->buffers().empty()) {
      ++statistics_.dropped;
      return false;
    }
    libcamera::FrameBuffer* buffer = request->buffers().begin()->second;
    const auto& metadata = buffer->metadata();
    if (metadata.status != libcamera::FrameMetadata::FrameSuccess || buffer->planes().empty()) {
      ++statistics_.incomplete;
      return false;
    }
    const auto& plane = buffer->planes()[0];
    auto found = mapped_.find(buffer);
    if (found == mapped_.end()) {
      const std::size_t length = plane.offset + plane.length;
      void* data = mmap(nullptr, length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
      if (data == MAP_FAILED) {
        ++statistics_.dropped;
        return false;
      }
      maps_.emplace_back(data, length);
      found = mapped_.emplace(buffer, static_cast<unsigned char*>(data) + plane.offset).first;
    }
    const std::size_t used =
        metadata.planes().empty() ? plane.length : metadata.planes()[0].bytesused;
    cv::Mat image = DecodeFrame(raw_, found->second, used, width_, height_,
                                raw_ == RawFormat::kMjpeg ? 0 : stride_);
    if (image.empty()) {
      ++statistics_.incomplete;
      return false;
    }
    RecordFrameLocked(have_sequence_ && metadata.sequence > last_sequence_ + 1
                          ? static_cast<std::int64_t>(metadata.sequence - last_sequence_ - 1)
                          : 0);
    have_sequence_ = true;
    last_sequence_ = metadata.sequence;
    frame->camera = camera_index();
    frame->stamp.frame_index = next_index_++;
    const auto sensor = request->metadata().get(libcamera::controls::SensorTimestamp);
    frame->stamp.device_timestamp_ns =
        sensor ? *sensor : static_cast<std::int64_t>(metadata.timestamp);
    frame->stamp.host_timestamp_ns = HostNowNs();
    frame->format = image.channels() == 1 ? PixelFormat::kMono8 : PixelFormat::kBgr8;
    frame->image = std::move(image);
    return true;
  }

  std::shared_ptr<libcamera::Camera> camera_;
  std::unique_ptr<libcamera::CameraConfiguration> config_;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
  std::vector<std::unique_ptr<libcamera::Request>> requests_;
  std::vector<std::pair<void*, std::size_t>> maps_;
  std::map<libcamera::FrameBuffer*, unsigned char*> mapped_;
  RawFormat raw_ = RawFormat::kBgr24;
  int width_ = 0, height_ = 0, stride_ = 0;
  bool configured_ = false;
  bool streaming_ = false;
  std::atomic<bool> lost_{false};
  bool have_sequence_ = false;
  unsigned last_sequence_ = 0;
  std::int64_t next_index_ = 0;

  std::mutex queue_mutex_;
  std::condition_variable queue_ready_;
  std::deque<libcamera::Request*> completed_;
};

}  // namespace

std::unique_ptr<CameraSource> OpenLibcameraCamera(const CameraUri& uri, int camera_index) {
  if (uri.target.empty()) throw InputError(uri.text + ": expected libcamera://CAMERA-ID");
  return std::make_unique<LibcameraCamera>(uri, camera_index);
}

std::vector<std::string> DiscoverLibcameraCameras() {
  std::vector<std::string> uris;
  libcamera::CameraManager* manager = Manager(nullptr);
  if (manager == nullptr) return uris;
  for (const auto& camera : manager->cameras()) uris.push_back("libcamera://" + camera->id());
  return uris;
}

}  // namespace scanimate::acquisition::internal
