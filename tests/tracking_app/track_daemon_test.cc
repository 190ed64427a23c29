// The tracker daemon: its config, and the daemon itself on real ZeroMQ
// sockets on loopback, fed `sil` messages of a known pose's silhouettes; the
// `scanimate track --config` process answering status and stopping on
// SIGTERM. Every wait is bounded.
#include "scanimate/tracking/track_daemon.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <numeric>
#include <optional>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <zmq.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/net/wire.h"
#include "scanimate/net/wire_socket.h"
#include "scanimate/sim/rig.h"
#include "scanimate/tracking/template_body.h"
#include "testing/input_error.h"
#include "testing/spawn.h"
#include "testing/temp_folder.h"
#include "tracker_state_file.h"

namespace scanimate::tracking {
namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::SpawnLogged;
using test_support::TempFolder;
using ::testing::AllOf;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

constexpr int kCameras = 4;

int FreePort() {
  zmq::context_t context;
  zmq::socket_t probe(context, zmq::socket_type::rep);
  probe.bind("tcp://127.0.0.1:*");
  const std::string endpoint = probe.get(zmq::sockopt::last_endpoint);
  return std::stoi(endpoint.substr(endpoint.rfind(':') + 1));
}

fs::path WriteFile(const fs::path& file, const std::string& text) {
  std::ofstream(file) << text;
  return file;
}

Calibration SmallRig() {
  sim::RigOptions rig;
  rig.num_cameras = kCameras;
  rig.width = 160;
  rig.height = 120;
  return sim::MakeRig(rig);
}

// The calibration and a shape file in `folder`; returns the config's lines
// naming them.
std::string RigFiles(const fs::path& folder) {
  WriteCalibration(folder / "calibration.yaml", SmallRig());
  WritePerformerShape(folder / "shape.json", PerformerShape{});
  return "calibration: " + (folder / "calibration.yaml").string() +
         "\nshape: " + (folder / "shape.json").string() + "\n";
}

// The template's silhouette in each camera: its triangles projected and filled.
std::vector<cv::Mat> RenderSilhouettes(const Calibration& calibration, const TemplateBody& body,
                                       const PoseVector& pose) {
  const Vertices posed = body.Pose(pose);
  const Mesh& mesh = body.zero_pose_mesh();
  std::vector<cv::Mat> masks;
  for (const Camera& camera : calibration.cameras) {
    cv::Mat mask(camera.intrinsics.height, camera.intrinsics.width, CV_8UC1, cv::Scalar(0));
    for (int f = 0; f < mesh.F.rows(); ++f) {
      std::array<cv::Point, 3> corners;
      bool visible = true;
      for (int i = 0; i < 3; ++i) {
        Eigen::Vector2d pixel;
        visible = visible && camera.Project(posed.row(mesh.F(f, i)).transpose(), &pixel);
        corners[i] = cv::Point(static_cast<int>(std::lround(pixel.x())),
                               static_cast<int>(std::lround(pixel.y())));
      }
      if (visible) cv::fillConvexPoly(mask, corners.data(), 3, cv::Scalar(255));
    }
    masks.push_back(mask);
  }
  return masks;
}

TEST(TrackDaemonConfigTest, ReadsAConfigAndNamesEveryBadKey) {
  TempFolder temp("track_daemon");
  const std::string rig = RigFiles(temp.path());
  const TrackDaemonConfig config = ReadTrackDaemonConfig(
      WriteFile(temp / "good.yaml", rig + "name: t1\nsubscribe:\n  - tcp://127.0.0.1:6000\n"
                                          "  - tcp://127.0.0.1:6001\ntracker:\n  threads: 2\n"));
  EXPECT_EQ(config.name, "t1");
  EXPECT_EQ(config.subscribe.size(), 2u);
  EXPECT_EQ(config.tracker.threads, 2);
  EXPECT_DOUBLE_EQ(config.tracker.frame_budget_ms, 40.0) << "one period by default";

  struct Bad {
    std::string text, message;
  };
  for (const Bad& bad : std::vector<Bad>{
           {"name: x\n", "calibration: missing"},
           {rig + "subscrbe: []\n", "subscrbe: unknown key"},
           {rig + "subscribe: []\n", "subscribe: expected a non-empty list"},
           {rig + "subscribe:\n  - tcp://127.0.0.1:6000\n  - tcp://127.0.0.1:*\n",
            "subscribe[1]: 'tcp://127.0.0.1:*': the port must be in 1..65535"},
           {rig + "subscribe: tcp://localhost:5550\n", "the host 'localhost' must be an IP"},
           {rig + "publish: tcp://127.0.0.1:99999\n", "publish: 'tcp://127.0.0.1:99999'"},
           {rig + "publish: tcp://127.0.0.1:7000\ncontrol: tcp://127.0.0.1:7000\n",
            "control: the same endpoint as publish"},
           {rig + "publish: tcp://10.0.0.5:5560\n", "security.secret_key: needed"},
           {rig + "subscribe: tcp://10.0.0.7:5550\nsecurity:\n  secret_key: k.key_secret\n",
            "security.server_key: needed: tcp://10.0.0.7:5550 is not loopback"},
           {rig + "security:\n  mode: maybe\n", "security.mode: 'maybe' is not one of"},
           {rig + "sync:\n  mode: guess\n", "sync.mode: 'guess' is not one of"},
           {rig + "sync:\n  fps: .nan\n", "sync.fps: '.nan' is not a finite number"},
           {rig + "tracker:\n  max_iterations: 0\n", "tracker.max_iterations"},
           {rig + "tracker:\n  lost_iou: 2\n", "tracker.lost_iou"},
           {rig + "tracker:\n  budget: 3\n", "tracker.budget: unknown key"},
           {rig + "shape_frames: 1e400\n", "shape_frames"},
           {rig + "watchdog_interval_s: 0\n", "watchdog_interval_s"},
           {rig + "name: a\nname: b\n", "name: appears twice"},
       }) {
    const fs::path file = WriteFile(temp / "bad.yaml", bad.text);
    EXPECT_THAT(InputErrorOf([&] { ReadTrackDaemonConfig(file); }),
                AllOf(HasSubstr("bad.yaml"), HasSubstr(bad.message)))
        << bad.text;
  }
  // The calibration and shape are read when the daemon starts: named.
  const fs::path no_calibration =
      WriteFile(temp / "nocal.yaml", "calibration: " + (temp / "none.yaml").string() + "\n");
  EXPECT_THAT(InputErrorOf([&] { TrackDaemon daemon(ReadTrackDaemonConfig(no_calibration)); }),
              HasSubstr("none.yaml"));
}

TEST(TrackDaemonConfigTest, TheShippedDefaultConfigIsValid) {
  const TrackDaemonConfig config = ReadTrackDaemonConfig(
      fs::path(SCANIMATE_SOURCE_DIR) / "systemd" / "etc" / "scanimate" / "track.yaml");
  EXPECT_EQ(config.subscribe.size(), 1u);
  EXPECT_EQ(net::Resolve(config.publish, config.security.mode), net::SecurityMode::kCurve);
}

nlohmann::json QueryStatus(zmq::context_t& context, const std::string& endpoint) {
  zmq::socket_t control(context, zmq::socket_type::req);
  control.set(zmq::sockopt::rcvtimeo, 1000);
  control.set(zmq::sockopt::linger, 0);
  control.connect(endpoint);
  control.send(zmq::str_buffer("status"), zmq::send_flags::none);
  zmq::message_t reply;
  if (!control.recv(reply)) return {};
  return nlohmann::json::parse(reply.to_string());
}

// A publisher of the silhouettes of one pose, rig frame after rig frame.
class SilPublisher {
 public:
  SilPublisher(zmq::context_t& context, int port) : socket_(context, zmq::socket_type::pub) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.bind("tcp://127.0.0.1:" + std::to_string(port));
  }
  // Stamped now, or at `host_ns`.
  void SendFrameSet(const std::vector<cv::Mat>& masks, std::int64_t host_ns = 0) {
    const std::int64_t now =
        host_ns != 0
            ? host_ns
            : std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
                  .count();
    last_host_ns_ = now;
    for (int c = 0; c < static_cast<int>(masks.size()); ++c) {
      net::SilhouetteMessage message;
      message.envelope.sender = "test/cam" + std::to_string(c);
      message.envelope.sequence = static_cast<std::uint64_t>(frame_);
      message.camera = c;
      message.camera_name = "cam" + std::to_string(c);
      message.stamp = {frame_, frame_ * 40'000'000, now};
      message.mask = masks[c];
      net::SendMessage(socket_, net::EncodeSilhouette(message));
    }
    ++frame_;
  }
  void SendRaw(net::WireMessage message) { net::SendMessage(socket_, std::move(message)); }
  std::int64_t next_frame() const { return frame_; }
  std::int64_t last_host_ns() const { return last_host_ns_; }

 private:
  zmq::socket_t socket_;
  std::int64_t frame_ = 0;
  std::int64_t last_host_ns_ = 0;
};

// The daemon running on its own thread, with a subscriber to its pose
// messages; stopped and joined however the test leaves.
class DaemonOnThread {
 public:
  DaemonOnThread(zmq::context_t& context, const TrackDaemonConfig& config)
      : daemon_(config), poses_(context, zmq::socket_type::sub) {
    poses_.set(zmq::sockopt::rcvtimeo, 100);
    poses_.set(zmq::sockopt::linger, 0);
    poses_.set(zmq::sockopt::subscribe, "pose");
    poses_.connect(daemon_.publish_endpoint());
    runner_ = std::thread([this] { daemon_.Run(stop_, [this] { ready_ = true; }); });
  }
  ~DaemonOnThread() {
    stop_ = true;
    runner_.join();
  }
  TrackDaemon& daemon() { return daemon_; }
  zmq::socket_t& poses() { return poses_; }
  bool ready() const { return ready_; }

 private:
  TrackDaemon daemon_;
  zmq::socket_t poses_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> ready_{false};
  std::thread runner_;
};

// The daemon on its own thread, fed rendered silhouettes over TCP on
// loopback: pose messages come out with the 39 parameters and the posed
// template; bad messages are counted and dropped, never fatal.
TEST(TrackDaemonTest, TracksSilMessagesIntoPoseMessagesOnLoopback) {
  TempFolder temp("track_daemon");
  const int sil_port = FreePort();
  const std::string text = RigFiles(temp.path()) +
                           "subscribe: tcp://127.0.0.1:" + std::to_string(sil_port) +
                           "\npublish: tcp://127.0.0.1:*\ncontrol: tcp://127.0.0.1:*\n"
                           "tracker:\n  frame_budget_ms: 500\nstate_file: state.bin\n";
  const TrackDaemonConfig config = ReadTrackDaemonConfig(WriteFile(temp / "track.yaml", text));
  EXPECT_EQ(config.state_file, temp / "state.bin") << "relative to the config's folder";
  zmq::context_t context;
  SilPublisher publisher(context, sil_port);
  std::optional<DaemonOnThread> running_storage(std::in_place, context, config);
  DaemonOnThread& running = *running_storage;
  TrackDaemon& daemon = running.daemon();
  zmq::socket_t& poses = running.poses();

  const Calibration calibration = SmallRig();
  const TemplateBody body;
  const std::vector<cv::Mat> masks = RenderSilhouettes(calibration, body, APose(30));
  std::vector<net::PoseMessage> received;
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  auto last_send = Clock::now() - std::chrono::seconds(1);
  while (received.size() < 3 && Clock::now() < deadline) {
    if (Clock::now() - last_send > std::chrono::milliseconds(40)) {
      publisher.SendFrameSet(masks);
      last_send = Clock::now();
    }
    net::WireMessage message;
    if (!net::ReceiveMessage(poses, &message)) continue;
    net::DecodeError error;
    std::optional<net::PoseMessage> pose = net::DecodePose(net::View(message), &error);
    ASSERT_TRUE(pose) << error.message;
    received.push_back(std::move(*pose));
    if (received.size() == 1) {
      // Subscribed: now garbage, a camera outside the rig and a mask of
      // the wrong size, each dropped and counted.
      publisher.SendRaw({"sil", {{1, 2, 3}}});
      net::SilhouetteMessage odd;
      odd.envelope.sender = "test/odd";
      odd.camera = 7;
      odd.mask = masks[0];
      publisher.SendRaw(net::EncodeSilhouette(odd));
      odd.camera = 1;
      odd.mask = cv::Mat(10, 10, CV_8UC1, cv::Scalar(255));
      publisher.SendRaw(net::EncodeSilhouette(odd));
    }
  }
  ASSERT_TRUE(running.ready());
  ASSERT_EQ(received.size(), 3u) << "no pose messages within 60 s";
  for (const net::PoseMessage& pose : received) {
    EXPECT_EQ(pose.envelope.sender, "tracker");
    EXPECT_EQ(pose.parameters.size(), static_cast<std::size_t>(kNumDofs));
    EXPECT_EQ(pose.vertices.rows(), body.num_vertices());
  }
  EXPECT_LT(received[0].envelope.sequence, received[2].envelope.sequence);

  nlohmann::json status;
  const auto status_deadline = Clock::now() + std::chrono::seconds(10);
  do {
    status = QueryStatus(context, daemon.control_endpoint());
  } while ((status.is_null() || status["dropped_messages"] != 3) && Clock::now() < status_deadline);
  ASSERT_FALSE(status.is_null()) << "the control socket does not answer";
  EXPECT_EQ(status["state"], "tracking");
  EXPECT_GE(status["published"].get<int>(), 3);
  EXPECT_GE(status["frame_sets"].get<int>(), 3);
  EXPECT_EQ(status["dropped_messages"].get<int>(), 3) << status.dump();
  for (const char* field : {"fps", "latency_ms", "iou", "lost_frames", "late_frames"})
    EXPECT_TRUE(status.contains(field)) << field;
  EXPECT_THAT(status["resume"].get<std::string>(), HasSubstr("missing; a global search first"));

  // Every tracked frame left its poses in state_file: a daemon started
  // after this one goes on from them (docs/track.md "Resuming").
  running_storage.reset();
  std::int64_t written_ns = 0;
  std::string why;
  const std::optional<TrackerState> state =
      ReadTrackerStateFile(config.state_file, &written_ns, &why);
  ASSERT_TRUE(state) << why;
  ASSERT_FALSE(state->empty());
  EXPECT_EQ(state->frames.size(), state->poses.size());
  EXPECT_NEAR(static_cast<double>(RealtimeNs() - written_ns) * 1e-9, 0.0, 60.0);
  const TrackDaemon restarted(config);
  EXPECT_THAT(restarted.Status().resume, HasSubstr("resumed from " + config.state_file.string()));
  // Too old, or damaged: a global search first, with the reason.
  WriteTrackerStateFile(config.state_file, *state, written_ns - 60'000'000'000);
  EXPECT_THAT(TrackDaemon(config).Status().resume, HasSubstr("s old; a global search first"));
  std::filesystem::resize_file(config.state_file, 20);
  EXPECT_THAT(TrackDaemon(config).Status().resume, HasSubstr("corrupt"));
  std::ofstream(config.state_file, std::ios::trunc) << "not a state\n";
  EXPECT_THAT(TrackDaemon(config).Status().resume, HasSubstr("corrupt"));
}

// Poses received until `count` have come (tried at least once, each try
// bounded by the socket's 100 ms receive timeout, all of them by `limit`).
std::vector<net::PoseMessage> ReceivePoses(zmq::socket_t& poses, std::size_t count,
                                           std::chrono::milliseconds limit) {
  std::vector<net::PoseMessage> received;
  const auto deadline = Clock::now() + limit;
  do {
    net::WireMessage message;
    if (!net::ReceiveMessage(poses, &message)) continue;
    if (auto pose = net::DecodePose(net::View(message))) received.push_back(std::move(*pose));
  } while (received.size() < count && Clock::now() < deadline);
  return received;
}

// skip_when_behind: false (a lossless run): a burst of frame sets, all
// ready at once, is tracked whole and in order; live (the default), the
// newest is tracked and the others skipped.
TEST(TrackDaemonTest, WithoutSkippingEveryFrameSetOfABurstIsTrackedInOrder) {
  for (const bool skip : {false, true}) {
    SCOPED_TRACE(skip ? "skip_when_behind: true" : "skip_when_behind: false");
    TempFolder temp("track_daemon_lossless");
    const int sil_port = FreePort();
    const std::string text =
        RigFiles(temp.path()) + "subscribe: tcp://127.0.0.1:" + std::to_string(sil_port) +
        "\npublish: tcp://127.0.0.1:*\ncontrol: tcp://127.0.0.1:*\ntracker:\n  "
        "frame_budget_ms: 0\nskip_when_behind: " +
        (skip ? "true" : "false") + "\n";
    const TrackDaemonConfig config = ReadTrackDaemonConfig(WriteFile(temp / "track.yaml", text));
    EXPECT_EQ(config.skip_when_behind, skip);
    zmq::context_t context;
    SilPublisher publisher(context, sil_port);
    DaemonOnThread running(context, config);
    const std::vector<cv::Mat> masks = RenderSilhouettes(SmallRig(), TemplateBody(), APose(30));
    // At the rig's pace until the first pose is out: subscribed, past the
    // global search.
    running.poses().set(zmq::sockopt::rcvtimeo, 1);
    const auto deadline = Clock::now() + std::chrono::seconds(60);
    for (auto next = Clock::now();
         ReceivePoses(running.poses(), 1, std::chrono::milliseconds(0)).empty() &&
         Clock::now() < deadline;) {
      publisher.SendFrameSet(masks);
      next += std::chrono::milliseconds(40);
      std::this_thread::sleep_until(next);
    }
    ASSERT_LT(Clock::now(), deadline) << "no pose within 60 s";
    constexpr int kBurst = 12;
    constexpr std::int64_t kPeriodNs = 40'000'000;
    const std::int64_t first = publisher.next_frame();
    // Sent at once, stamped on the rig's grid from the next slot on (a slot
    // already past is late, as a frame of it would be).
    const std::int64_t last_ns = publisher.last_host_ns();
    const std::int64_t now_ns =
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
            .count();
    const std::int64_t next_slot = (now_ns - last_ns) / kPeriodNs + 1;
    for (int k = 0; k < kBurst; ++k)
      publisher.SendFrameSet(masks, last_ns + (next_slot + k) * kPeriodNs);
    // The burst's poses (a paced set still waiting may come before them).
    std::vector<std::int64_t> frames;
    for (const auto limit = Clock::now() + std::chrono::seconds(skip ? 10 : 60);
         (frames.empty() || frames.back() < first + kBurst - 1) && Clock::now() < limit;) {
      for (const net::PoseMessage& pose :
           ReceivePoses(running.poses(), 1, std::chrono::milliseconds(100))) {
        if (pose.stamp.frame_index >= first) frames.push_back(pose.stamp.frame_index);
      }
    }
    const nlohmann::json status = QueryStatus(context, running.daemon().control_endpoint());
    if (!skip) {
      std::vector<std::int64_t> expected(kBurst);
      std::iota(expected.begin(), expected.end(), first);
      EXPECT_EQ(frames, expected);
      EXPECT_EQ(status["skipped_sets"].get<int>(), 0) << status.dump();
    } else {
      EXPECT_LT(frames.size(), static_cast<std::size_t>(kBurst));
      ASSERT_FALSE(frames.empty());
      EXPECT_EQ(frames.back(), first + kBurst - 1) << "the newest is tracked";
      EXPECT_GT(status["skipped_sets"].get<int>(), 0) << status.dump();
    }
  }
}

// Without `shape:` the daemon fits the performer's shape on its first
// `shape_frames` sets (state fitting_shape, no poses), then tracks with it:
// the posed template in the pose messages has the performer's stature.
TEST(TrackDaemonTest, FitsTheShapeWhenTrackYamlNamesNone) {
  TempFolder temp("track_daemon_shape");
  const int sil_port = FreePort();
  WriteCalibration(temp / "calibration.yaml", SmallRig());
  const std::string text =
      "calibration: " + (temp / "calibration.yaml").string() +
      "\nshape_frames: 2\nsubscribe: tcp://127.0.0.1:" + std::to_string(sil_port) +
      "\npublish: tcp://127.0.0.1:*\ncontrol: tcp://127.0.0.1:*\n"
      "tracker:\n  frame_budget_ms: 2000\n";
  const TrackDaemonConfig config = ReadTrackDaemonConfig(WriteFile(temp / "track.yaml", text));
  ASSERT_TRUE(config.shape.empty());
  zmq::context_t context;
  SilPublisher publisher(context, sil_port);
  DaemonOnThread running(context, config);
  TrackDaemon& daemon = running.daemon();
  zmq::socket_t& poses = running.poses();

  // A performer 12 % taller than the template, in an A-pose.
  PerformerShape performer;
  performer.skeleton = BodyShape().ScaledToHeight(1.12 * BodyShape().Height());
  performer.girths = SegmentGirths().ScaledGirths(1.12);
  const TemplateBody body(performer.skeleton, performer.girths);
  const std::vector<cv::Mat> masks = RenderSilhouettes(SmallRig(), body, APose(45));
  std::optional<net::PoseMessage> received;
  bool saw_fitting = false;
  const auto deadline = Clock::now() + std::chrono::seconds(90);
  auto last_send = Clock::now() - std::chrono::seconds(1);
  while (!received && Clock::now() < deadline) {
    if (Clock::now() - last_send > std::chrono::milliseconds(40)) {
      publisher.SendFrameSet(masks);
      last_send = Clock::now();
      if (!saw_fitting) {
        const nlohmann::json status = QueryStatus(context, daemon.control_endpoint());
        saw_fitting = !status.is_null() && status["state"] == "fitting_shape";
      }
    }
    net::WireMessage message;
    if (!net::ReceiveMessage(poses, &message)) continue;
    net::DecodeError error;
    received = net::DecodePose(net::View(message), &error);
    ASSERT_TRUE(received) << error.message;
  }
  ASSERT_TRUE(received) << "no pose message within 90 s";
  EXPECT_TRUE(saw_fitting);
  const nlohmann::json status = QueryStatus(context, daemon.control_endpoint());
  EXPECT_EQ(status["state"], "tracking") << status.dump();
  // The stature of the posed template in the message: the fitted one's is
  // the performer's, not the built template's (12 % shorter).
  auto stature = [](const auto& vertices) {
    return static_cast<double>(vertices.col(1).maxCoeff() - vertices.col(1).minCoeff());
  };
  const double fitted = stature(received->vertices);
  const double truth = stature(body.Pose(APose(45)));
  const double built = stature(TemplateBody().Pose(APose(45)));
  std::printf("stature in the A-pose: performer %.3f m, template %.3f m, fitted %.3f m\n", truth,
              built, fitted);
  EXPECT_LT(std::abs(fitted - truth), 0.3 * std::abs(built - truth));
}

// Waits (bounded) for a child to exit; returns its exit code, or -1 (and
// kills it) when it does not.
int WaitFor(pid_t pid, std::chrono::seconds limit) {
  const auto deadline = Clock::now() + limit;
  while (Clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

std::string ReadText(const fs::path& file) {
  std::ifstream in(file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// `scanimate track --config`: status on its control socket, SIGTERM exits
// 0; a bad config exits 2 naming the key.
TEST(TrackDaemonTest, TheProgramAnswersStatusAndStopsOnSigterm) {
  TempFolder temp("track_daemon");
  const int control_port = FreePort();
  const fs::path config =
      WriteFile(temp / "track.yaml",
                RigFiles(temp.path()) + "subscribe: tcp://127.0.0.1:" + std::to_string(FreePort()) +
                    "\npublish: tcp://127.0.0.1:" + std::to_string(FreePort()) +
                    "\ncontrol: tcp://127.0.0.1:" + std::to_string(control_port) + "\n");
  const pid_t daemon =
      SpawnLogged({SCANIMATE_EXE, "track", "--config", config.string()}, temp / "log");
  ASSERT_GT(daemon, 0);
  zmq::context_t context;
  nlohmann::json status;
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (status.is_null() && Clock::now() < deadline) {
    status = QueryStatus(context, "tcp://127.0.0.1:" + std::to_string(control_port));
  }
  EXPECT_FALSE(status.is_null()) << ReadText(temp / "log");
  EXPECT_EQ(status["state"], "tracking") << status.dump();
  EXPECT_EQ(status["published"], 0);
  kill(daemon, SIGTERM);
  EXPECT_EQ(WaitFor(daemon, std::chrono::seconds(10)), 0) << ReadText(temp / "log");
  EXPECT_THAT(ReadText(temp / "log"), HasSubstr("track: stopped"));

  const fs::path bad = WriteFile(temp / "bad.yaml", RigFiles(temp.path()) + "tracker:\n  x: 1\n");
  EXPECT_EQ(WaitFor(SpawnLogged({SCANIMATE_EXE, "track", "--config", bad.string()}, temp / "log"),
                    std::chrono::seconds(30)),
            2);
  EXPECT_THAT(ReadText(temp / "log"), HasSubstr("bad.yaml:4: tracker.x: unknown key"));
}

}  // namespace
}  // namespace scanimate::tracking
