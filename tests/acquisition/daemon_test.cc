// The acquire daemon and the recorder in this process, on their threads, fed
// by a tiny replayed session: what the process tests in acquire_test.cc do,
// without the program or the renderer, so that ThreadSanitizer sees every
// thread (docs/testing.md). Status is read while the cameras stream.
#include <atomic>
#include <chrono>
#include <exception>
#include <filesystem>
#include <map>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <zmq.hpp>

#include "scanimate/acquisition/acquire.h"
#include "scanimate/acquisition/recorder.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/session.h"
#include "scanimate/net/wire_socket.h"
#include "testing/temp_folder.h"

namespace scanimate::acquisition {
namespace {

namespace fs = std::filesystem;
using test_support::TempFolder;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

// A bound on failure only: a passing test stops waiting as soon as what it
// waits for has happened (seconds under a sanitizer, less elsewhere).
constexpr std::chrono::seconds kBound(60);

constexpr int kWidth = 64, kHeight = 48, kCameras = 2;

// Two cameras, five frames each 40 ms apart: a bright square crossing a grey
// studio; the plates (background/camK.png) are the empty studio.
fs::path WriteSession(const fs::path& folder) {
  SessionInfo info;
  info.width = kWidth;
  info.height = kHeight;
  info.fps = 25;
  info.cameras = {"cam0", "cam1"};
  info.start_time_utc = "2026-01-01T00:00:00Z";
  const fs::path session = folder / "session";
  SessionWriter writer(session, info);
  const cv::Mat studio(kHeight, kWidth, CV_8UC3, cv::Scalar::all(90));
  for (int k = 0; k < 5; ++k) {
    for (int c = 0; c < kCameras; ++c) {
      cv::Mat frame = studio.clone();
      cv::rectangle(frame, cv::Rect(8 + 6 * k, 10 + 4 * c, 16, 20), cv::Scalar(250, 240, 230),
                    cv::FILLED);
      writer.WriteFrame(
          c, FrameStamp{k, 40'000'000LL * k, 1'700'000'000'000'000'000LL + 40'000'000LL * k},
          frame);
    }
  }
  writer.Finish();
  fs::create_directories(folder / "background");
  for (int c = 0; c < kCameras; ++c)
    WriteImageFile(folder / "background" / ("cam" + std::to_string(c) + ".png"), studio);
  return session;
}

// Both cameras replayed at the recorded rate and looped; sockets on
// loopback ports the system picks.
AcquireConfig ConfigFor(const fs::path& folder, const fs::path& session) {
  AcquireConfig config;
  config.host = "in-process";
  config.publish = "tcp://127.0.0.1:*";
  config.control = "tcp://127.0.0.1:*";
  config.watchdog_interval_s = 0.05;  // on_alive runs often
  for (int c = 0; c < kCameras; ++c) {
    AcquireCameraConfig camera;
    camera.name = "cam" + std::to_string(c);
    camera.uri = "replay://" + session.string() + "?camera=" + std::to_string(c) + "&loop=1";
    camera.rig_index = c;
    camera.background = folder / "background" / (camera.name + ".png");
    config.cameras.push_back(camera);
  }
  return config;
}

TEST(AcquireDaemonInProcessTest, PublishesEveryCameraAndAnswersStatusWhileStreaming) {
  TempFolder temp("daemon");
  const AcquireConfig config = ConfigFor(temp.path(), WriteSession(temp.path()));
  AcquireDaemon daemon(config);
  zmq::context_t context;
  zmq::socket_t subscriber(context, zmq::socket_type::sub);
  subscriber.set(zmq::sockopt::linger, 0);
  subscriber.set(zmq::sockopt::rcvtimeo, 100);
  subscriber.set(zmq::sockopt::subscribe, "");
  subscriber.connect(daemon.publish_endpoint());
  zmq::socket_t control(context, zmq::socket_type::req);
  control.set(zmq::sockopt::linger, 0);
  control.set(zmq::sockopt::rcvtimeo, static_cast<int>(kBound.count() * 1000));
  control.connect(daemon.control_endpoint());

  std::atomic<bool> stop{false}, ready{false};
  std::atomic<int> alive{0};
  std::exception_ptr failure;
  std::thread runner([&] {
    try {
      daemon.Run(
          stop, [&] { ready = true; }, [&] { ++alive; });
    } catch (...) {
      failure = std::current_exception();
    }
  });
  // Stops the daemon however the test leaves (an ASSERT returns early).
  struct StopAndJoin {
    std::atomic<bool>& stop;
    std::thread& thread;
    ~StopAndJoin() {
      stop = true;
      if (thread.joinable()) thread.join();
    }
  } stop_and_join{stop, runner};

  // Silhouettes of both cameras, while this thread also reads the status the
  // capture threads update.
  std::map<int, int> received;
  std::int64_t status_reads = 0;
  const auto deadline = Clock::now() + kBound;
  while ((received[0] < 12 || received[1] < 12) && Clock::now() < deadline) {
    net::WireMessage message;
    if (net::ReceiveMessage(subscriber, &message)) {
      const auto silhouette = net::DecodeSilhouette(net::View(message));
      ASSERT_TRUE(silhouette) << "a published message does not decode";
      EXPECT_EQ(silhouette->envelope.sender, "in-process/cam" + std::to_string(silhouette->camera));
      EXPECT_EQ(silhouette->mask.size(), cv::Size(kWidth, kHeight));
      EXPECT_GT(cv::countNonZero(silhouette->mask), 0) << "the square is foreground";
      ++received[silhouette->camera];
    }
    for (const CameraStatus& status : daemon.Status()) status_reads += status.published >= 0;
    EXPECT_THAT(daemon.StatusJson(), HasSubstr("\"in-process\""));
  }
  EXPECT_GE(received[0], 12);
  EXPECT_GE(received[1], 12);  // cam1's frames keep coming after cam0's loops
  EXPECT_GT(status_reads, 0);

  // The control socket answers on the daemon's thread, meanwhile.
  control.send(zmq::str_buffer("status"), zmq::send_flags::none);
  zmq::message_t reply;
  ASSERT_TRUE(control.recv(reply)) << "no status within " << kBound.count() << " s";
  EXPECT_THAT(reply.to_string(), HasSubstr("\"cam1\""));

  const std::vector<CameraStatus> status = daemon.Status();
  ASSERT_EQ(status.size(), 2u);
  for (const CameraStatus& camera : status) {
    EXPECT_EQ(camera.state, CameraState::kStreaming) << camera.name << ": " << camera.last_error;
    EXPECT_GE(camera.published, 12) << camera.name;
    EXPECT_EQ(camera.last_error, "") << camera.name;
  }
  stop = true;
  runner.join();
  if (failure) std::rethrow_exception(failure);
  EXPECT_TRUE(ready);
}

TEST(RecorderInProcessTest, EveryCameraRecordsOnItsOwnThread) {
  TempFolder temp("daemon");
  const fs::path session = WriteSession(temp.path());
  const AcquireConfig config = ConfigFor(temp.path(), session);
  RecordOptions options;
  options.output_folder = temp.path() / "recorded";
  options.frames = 8;  // past the loop of the five recorded frames
  options.check_disk = false;
  const std::atomic<bool> stop{false};
  const RecordSummary summary = Record(config, options, stop);
  EXPECT_EQ(summary.frames, 16);
  EXPECT_TRUE(summary.camera_errors.empty());
  const SessionReader recorded(options.output_folder), source(session);
  for (int c = 0; c < kCameras; ++c) {
    ASSERT_EQ(recorded.frames(c).size(), 8u);
    for (std::size_t k = 0; k < 8; ++k) {
      EXPECT_EQ(recorded.frames(c)[k].frame_index, static_cast<std::int64_t>(k)) << c;
      EXPECT_EQ(cv::norm(recorded.ReadFrame(c, k), source.ReadFrame(c, k % 5), cv::NORM_INF), 0);
      EXPECT_GT(cv::countNonZero(recorded.ReadMask(c, k)), 0) << "camera " << c << " frame " << k;
    }
  }
}

}  // namespace
}  // namespace scanimate::acquisition
