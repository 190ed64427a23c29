// The retarget daemon: its config, and the daemon itself on real ZeroMQ
// sockets on loopback, fed `pose` messages of a generated walk of the
// template: the `scan` messages it publishes match the retarget core's
// output for the same poses; bad poses are counted, not fatal; the
// recording is complete when it stops; the `scanimate retarget --config`
// process answers status and stops on SIGTERM. Every wait is bounded.
#include "scanimate/retarget/retarget_daemon.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <numeric>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/staging_folder.h"
#include "scanimate/net/wire.h"
#include "scanimate/net/wire_socket.h"
#include "scanimate/retarget/correspondences.h"
#include "scanimate/sim/motion.h"
#include "scanimate/tracking/template_body.h"
#include "testing/input_error.h"
#include "testing/spawn.h"
#include "testing/temp_folder.h"

namespace scanimate::retarget {
namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::SpawnLogged;
using test_support::TempFolder;
using ::testing::AllOf;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

std::int64_t RealtimeNs() {
  timespec now{};
  clock_gettime(CLOCK_REALTIME, &now);
  return static_cast<std::int64_t>(now.tv_sec) * 1'000'000'000LL + now.tv_nsec;
}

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

std::string ReadText(const fs::path& file) {
  std::ifstream in(file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A small generated case: the built template walking (what the tracker
// sends: its posed vertices), and as the scan the template of another body
// (shorter, 20 % wider) at the template's resolution (a few thousand
// triangles), with markers on its own segments.
struct Motion {
  Mesh reference;
  Mesh target;
  Correspondences correspondences;
  std::vector<Vertices> poses;
};

const Motion& Walk() {
  static const Motion* motion = [] {
    const tracking::TemplateBody body;
    const tracking::PoseVector rest = tracking::APose(45);
    const tracking::TemplateBody other(
        tracking::BodyShape().ScaledToHeight(0.9 * tracking::BodyShape().Height()),
        tracking::SegmentGirths().ScaledGirths(1.2));
    auto* m = new Motion;
    m->reference = body.ReferenceMesh(rest);
    m->target = other.ReferenceMesh(rest);
    for (int t : tracking::TemplateMarkerTriangles(body.triangle_bone(), 4))
      m->correspondences.pairs.push_back({t, t, ""});
    sim::WalkOptions walk;
    walk.duration_s = 0.4;  // 11 frames at 25 fps
    const tracking::MotionClip clip = sim::GenerateWalk(walk);
    for (const tracking::PoseVector& pose : clip.poses) m->poses.push_back(body.Pose(pose));
    return m;
  }();
  return *motion;
}

RetargetOptions TestOptions() {
  RetargetOptions options;
  options.num_threads = 1;
  return options;
}

// The inputs in `folder`; returns the config's lines naming them.
std::string InputFiles(const fs::path& folder) {
  const Motion& walk = Walk();
  WriteMesh(folder / "template_reference.obj", walk.reference, MeshFormat::kObj);
  WriteMesh(folder / "scan.ply", walk.target, MeshFormat::kPlyBinary);
  WriteCorrespondences(folder / "correspondences.json", walk.correspondences);
  return "template_reference: " + (folder / "template_reference.obj").string() +
         "\ntarget: " + (folder / "scan.ply").string() +
         "\ncorrespondences: " + (folder / "correspondences.json").string() +
         "\nretarget:\n  threads: 1\n";
}

TEST(RetargetDaemonConfigTest, ReadsAConfigAndNamesEveryBadKey) {
  TempFolder temp("retargetd_config");
  const std::string inputs = InputFiles(temp.path());
  const RetargetDaemonConfig defaults =
      ReadRetargetDaemonConfig(WriteFile(temp / "defaults.yaml", inputs));
  EXPECT_EQ(defaults.subscribe, std::vector<std::string>{"tcp://127.0.0.1:5560"});
  EXPECT_EQ(defaults.publish, "tcp://127.0.0.1:5570");
  EXPECT_EQ(defaults.control, "tcp://127.0.0.1:5571");
  EXPECT_EQ(defaults.scan_id, "scan.ply");
  EXPECT_TRUE(defaults.record_folder.empty());
  EXPECT_TRUE(defaults.retarget.setup_cache.empty());

  const RetargetDaemonConfig config = ReadRetargetDaemonConfig(WriteFile(
      temp / "good.yaml",
      "name: r1\nsubscribe:\n  - tcp://127.0.0.1:6000\n  - tcp://127.0.0.1:6001\n"
      "template_reference: t.obj\ntarget: s.ply\ncorrespondences: c.json\nscan_id: body\n"
      "retarget:\n  method: direct\n  constraints: none\n  constraint_weight: 2\n  threads: 2\n"
      "record:\n  folder: out\n  pc2: true\n  ply: false\nwatchdog_interval_s: 1\n"));
  EXPECT_EQ(config.name, "r1");
  EXPECT_EQ(config.subscribe.size(), 2u);
  EXPECT_EQ(config.template_reference, temp / "t.obj") << "relative to the config's folder";
  EXPECT_EQ(config.scan_id, "body");
  EXPECT_EQ(config.retarget.method, RetargetMethod::kDirect);
  EXPECT_EQ(config.retarget.constraints, PositionConstraints::kNone);
  EXPECT_DOUBLE_EQ(config.retarget.constraint_weight, 2.0);
  EXPECT_EQ(config.retarget.num_threads, 2);
  EXPECT_EQ(config.record_folder, temp / "out");
  EXPECT_TRUE(config.record_pc2);
  EXPECT_FALSE(config.record_ply);
  EXPECT_DOUBLE_EQ(config.watchdog_interval_s, 1.0);
  const RetargetDaemonConfig cached = ReadRetargetDaemonConfig(
      WriteFile(temp / "cached.yaml",
                "template_reference: t.obj\ntarget: s.ply\ncorrespondences: c.json\n"
                "retarget:\n  setup_cache: cache/setup.bin\n"));
  EXPECT_EQ(cached.retarget.setup_cache, temp / "cache" / "setup.bin")
      << "relative to the config's folder";

  struct Bad {
    std::string text, message;
  };
  const std::string files = "template_reference: t.obj\ntarget: s.ply\ncorrespondences: c.json\n";
  for (const Bad& bad : std::vector<Bad>{
           {"target: s.ply\ncorrespondences: c.json\n", "template_reference: missing"},
           {"template_reference: t.obj\ncorrespondences: c.json\n", "target: missing"},
           {"template_reference: t.obj\ntarget: s.ply\n", "correspondences: missing"},
           {files + "subscrbe: []\n", "subscrbe: unknown key"},
           {files + "subscribe: []\n", "subscribe: expected a non-empty list"},
           {files + "subscribe:\n  - tcp://127.0.0.1:6000\n  - tcp://127.0.0.1:*\n",
            "subscribe[1]: 'tcp://127.0.0.1:*': the port must be in 1..65535"},
           {files + "publish: tcp://127.0.0.1:99999\n", "publish: 'tcp://127.0.0.1:99999'"},
           {files + "publish: tcp://127.0.0.1:7000\ncontrol: tcp://127.0.0.1:7000\n",
            "control: the same endpoint as publish"},
           {files + "publish: tcp://10.0.0.5:5570\n", "security.secret_key: needed"},
           {files + "subscribe: tcp://10.0.0.7:5560\nsecurity:\n  secret_key: k.key_secret\n",
            "security.server_key: needed: tcp://10.0.0.7:5560 is not loopback"},
           {files + "security:\n  mode: maybe\n", "security.mode: 'maybe' is not one of"},
           {files + "retarget:\n  constraints: some\n",
            "retarget.constraints: 'some' is not one of"},
           {files + "retarget:\n  method: slow\n", "retarget.method: 'slow' is not one of"},
           {files + "retarget:\n  constraint_weight: 0\n", "retarget.constraint_weight"},
           {files + "retarget:\n  constraint_weight: .nan\n", "retarget.constraint_weight"},
           {files + "retarget:\n  threads: 100000\n", "retarget.threads"},
           {files + "retarget:\n  weight: 1\n", "retarget.weight: unknown key"},
           {files + "retarget:\n  method: direct\n  setup_cache: c.bin\n",
            "retarget.setup_cache: only the fast method"},
           {files + "record:\n  ply: true\n", "record.folder: missing"},
           {files + "record:\n  folder: x\n  ply: false\n", "record: records nothing"},
           {files + "record:\n  folder: x\n  obj: true\n", "record.obj: unknown key"},
           {files + "watchdog_interval_s: 0\n", "watchdog_interval_s"},
           {files + "name: a\nname: b\n", "name: appears twice"},
       }) {
    const fs::path file = WriteFile(temp / "bad.yaml", bad.text);
    EXPECT_THAT(InputErrorOf([&] { ReadRetargetDaemonConfig(file); }),
                AllOf(HasSubstr("bad.yaml:"), HasSubstr(bad.message)))
        << bad.text;
  }
  // The inputs are read when the daemon starts: named.
  const fs::path no_target =
      WriteFile(temp / "notarget.yaml",
                "template_reference: template_reference.obj\ntarget: none.ply\n"
                "correspondences: correspondences.json\n");
  EXPECT_THAT(InputErrorOf([&] { RetargetDaemon daemon(ReadRetargetDaemonConfig(no_target)); }),
              HasSubstr("none.ply"));
}

TEST(RetargetDaemonConfigTest, TheShippedDefaultConfigIsValid) {
  const RetargetDaemonConfig config = ReadRetargetDaemonConfig(
      fs::path(SCANIMATE_SOURCE_DIR) / "systemd" / "etc" / "scanimate" / "retarget.yaml");
  EXPECT_EQ(config.subscribe.size(), 1u);
  EXPECT_EQ(net::Resolve(config.publish, config.security.mode), net::SecurityMode::kCurve);
  EXPECT_EQ(config.template_reference.filename(), "template_reference.obj");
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

// retarget.yaml in `temp`: the test's inputs, subscribed to `pose_port`,
// publishing and answering on free loopback ports, then `extra` keys.
RetargetDaemonConfig LoopbackConfig(const TempFolder& temp, int pose_port,
                                    const std::string& extra = "") {
  return ReadRetargetDaemonConfig(WriteFile(
      temp / "retarget.yaml",
      InputFiles(temp.path()) + "subscribe: tcp://127.0.0.1:" + std::to_string(pose_port) +
          "\npublish: tcp://127.0.0.1:*\ncontrol: tcp://127.0.0.1:*\n" + extra));
}

// Stands in for the tracker: a `pose` PUB socket.
class PosePublisher {
 public:
  PosePublisher(zmq::context_t& context, int port) : socket_(context, zmq::socket_type::pub) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.bind("tcp://127.0.0.1:" + std::to_string(port));
  }
  // Frame `frame` of the walk, stamped now.
  void Send(int frame, const Vertices& posed) {
    net::PoseMessage message;
    message.envelope.sender = "test-tracker";
    message.envelope.sequence = sequence_++;
    message.stamp = {frame, frame * 40'000'000LL, RealtimeNs()};
    message.parameters.assign(net::kNumPoseParameters, 0.0);
    message.vertices = posed.cast<float>();
    net::SendMessage(socket_, net::EncodePose(message));
  }
  void SendRaw(net::WireMessage message) { net::SendMessage(socket_, std::move(message)); }

 private:
  zmq::socket_t socket_;
  std::uint64_t sequence_ = 0;
};

// The daemon running on its own thread, with a subscriber to its scan
// messages; stopped and joined however the test leaves.
class DaemonOnThread {
 public:
  DaemonOnThread(zmq::context_t& context, const RetargetDaemonConfig& config)
      : daemon_(config), scans_(context, zmq::socket_type::sub) {
    scans_.set(zmq::sockopt::rcvtimeo, 100);
    scans_.set(zmq::sockopt::linger, 0);
    scans_.set(zmq::sockopt::subscribe, "scan");
    scans_.connect(daemon_.publish_endpoint());
    runner_ = std::thread([this] { daemon_.Run(stop_, [this] { ready_ = true; }); });
  }
  ~DaemonOnThread() { Stop(); }
  void Stop() {
    stop_ = true;
    if (runner_.joinable()) runner_.join();
  }
  RetargetDaemon& daemon() { return daemon_; }
  zmq::socket_t& scans() { return scans_; }
  bool ready() const { return ready_; }

 private:
  RetargetDaemon daemon_;
  zmq::socket_t scans_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> ready_{false};
  std::thread runner_;
};

// Sends garbage until the daemon has counted one dropped: its subscription
// to us is then up.
void WaitUntilSubscribed(zmq::context_t& context, PosePublisher& publisher,
                         const std::string& control_endpoint) {
  nlohmann::json status;
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < deadline) {
    publisher.SendRaw({"pose", {{1, 2, 3}}});
    status = QueryStatus(context, control_endpoint);
    if (!status.is_null() && status["dropped"].get<int>() >= 1) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_FALSE(status.is_null()) << "the control socket does not answer";
  ASSERT_GE(status["dropped"].get<int>(), 1) << "the daemon received nothing within 30 s";
}

// Receives scan messages until one of frame `frame` arrives (bounded).
std::optional<net::ScanMessage> ReceiveScanOf(
    zmq::socket_t& scans, std::int64_t frame,
    std::chrono::milliseconds limit = std::chrono::seconds(30)) {
  const auto deadline = Clock::now() + limit;
  while (Clock::now() < deadline) {
    net::WireMessage message;
    if (!net::ReceiveMessage(scans, &message)) continue;
    net::DecodeError error;
    std::optional<net::ScanMessage> scan = net::DecodeScan(net::View(message), &error);
    EXPECT_TRUE(scan) << error.message;
    if (scan && scan->stamp.frame_index == frame) return scan;
  }
  return std::nullopt;
}

// The first pose, sent again every second until its scan comes back (our
// subscription to the daemon's scans may not be up when the first is
// published); the daemon may deform it more than once, to the same result.
std::optional<net::ScanMessage> FirstScan(PosePublisher& publisher, zmq::socket_t& scans,
                                          std::int64_t frame, const Vertices& posed) {
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < deadline) {
    publisher.Send(frame, posed);
    if (auto scan = ReceiveScanOf(scans, frame, std::chrono::seconds(1))) return scan;
  }
  return std::nullopt;
}

// The daemon on its own thread, fed the walk's poses over TCP on loopback
// one at a time: each scan message is the retarget core's deformation of
// that pose (the same options, the same order), with the pose's stamp;
// garbage and a pose of the wrong size are counted and dropped; then a
// burst of poses is either deformed or skipped, every one accounted for.
TEST(RetargetDaemonTest, DeformsPoseMessagesIntoScanMessagesOnLoopback) {
  TempFolder temp("retargetd");
  const int pose_port = FreePort();
  const RetargetDaemonConfig config = LoopbackConfig(temp, pose_port);
  const Motion& walk = Walk();
  zmq::context_t context;
  PosePublisher publisher(context, pose_port);
  DaemonOnThread running(context, config);
  RetargetDaemon& daemon = running.daemon();
  EXPECT_GT(daemon.Status().startup_s, 0.0);
  EXPECT_EQ(daemon.setup_summary().target_vertices, walk.target.V.rows());

  ASSERT_NO_FATAL_FAILURE(WaitUntilSubscribed(context, publisher, daemon.control_endpoint()));
  Vertices too_few = walk.poses[0].topRows(10);
  publisher.Send(0, too_few);

  Retargeter offline(walk.target, walk.reference, walk.correspondences, TestOptions());
  const double diagonal =
      (walk.target.V.colwise().maxCoeff() - walk.target.V.colwise().minCoeff()).norm();
  std::int64_t last_sequence = -1;
  const int frames = static_cast<int>(walk.poses.size());
  for (int frame = 0; frame < frames; ++frame) {
    std::optional<net::ScanMessage> scan;
    if (frame == 0) {
      scan = FirstScan(publisher, running.scans(), frame, walk.poses[frame]);
    } else {
      publisher.Send(frame, walk.poses[frame]);
      scan = ReceiveScanOf(running.scans(), frame);
    }
    ASSERT_TRUE(scan) << "no scan of frame " << frame << " within 30 s";
    const Vertices expected = offline.Deform(walk.poses[frame]);
    ASSERT_EQ(scan->vertices.rows(), expected.rows());
    const double worst = (scan->vertices.cast<double>() - expected).rowwise().norm().maxCoeff();
    EXPECT_LT(worst, 1e-5 * diagonal) << "frame " << frame;
    EXPECT_GT((expected - walk.target.V).rowwise().norm().maxCoeff(), 1e-3 * diagonal)
        << "frame " << frame << ": the scan does not move";
    EXPECT_EQ(scan->envelope.sender, "retargetd");
    EXPECT_EQ(scan->scan_id, "scan.ply");
    EXPECT_EQ(scan->stamp.device_timestamp_ns, frame * 40'000'000LL);
    EXPECT_GT(scan->stamp.host_timestamp_ns, 0);
    EXPECT_GT(static_cast<std::int64_t>(scan->envelope.sequence), last_sequence);
    last_sequence = static_cast<std::int64_t>(scan->envelope.sequence);
  }

  nlohmann::json status = QueryStatus(context, daemon.control_endpoint());
  ASSERT_FALSE(status.is_null());
  EXPECT_EQ(status["state"], "running");
  const int frames_in = status["frames_in"].get<int>();
  EXPECT_GE(status["frames_out"].get<int>(), frames) << status.dump();
  EXPECT_EQ(status["frames_out"].get<int>() + status["skipped"].get<int>(), frames_in);
  EXPECT_GE(status["dropped"].get<int>(), 2) << "garbage and the short pose";
  EXPECT_GT(status["startup_s"].get<double>(), 0.0);
  EXPECT_GT(status["latency_ms"].get<double>(), 0.0);
  EXPECT_GE(status["latency_p95_ms"].get<double>(), status["latency_ms"].get<double>());
  EXPECT_GT(status["capture_latency_samples"].get<int>(), 0);
  EXPECT_GE(status["capture_latency_ms"].get<double>(), status["latency_ms"].get<double>() * 0.5);
  EXPECT_EQ(status["last_frame_index"].get<int>(), frames - 1);
  EXPECT_EQ(status["scan_vertices"].get<int>(), walk.target.V.rows());
  for (const char* field : {"fps", "deform_ms", "recorded", "last_error", "scan_triangles"})
    EXPECT_TRUE(status.contains(field)) << field;

  // The short pose's reason is the last error (nothing failed since).
  EXPECT_THAT(status["last_error"].get<std::string>(),
              AllOf(HasSubstr("10 vertices"), HasSubstr("frame 0")));

  // A burst: whatever is waiting when the daemon looks is skipped to the
  // newest; every pose is either published or skipped, the last published.
  for (int frame = 0; frame < frames; ++frame) publisher.Send(100 + frame, walk.poses[frame]);
  ASSERT_TRUE(ReceiveScanOf(running.scans(), 100 + frames - 1)) << "no scan of the burst's last";
  status = QueryStatus(context, daemon.control_endpoint());
  EXPECT_EQ(status["frames_in"].get<int>(), frames_in + frames) << status.dump();
  EXPECT_EQ(status["frames_out"].get<int>() + status["skipped"].get<int>(), frames_in + frames)
      << status.dump();
  EXPECT_EQ(status["last_frame_index"].get<int>(), 100 + frames - 1);
}

// skip_when_behind: false (a lossless run): a burst of poses is deformed
// whole, in order, none skipped.
TEST(RetargetDaemonTest, WithoutSkippingEveryPoseOfABurstComesOutInOrder) {
  TempFolder temp("retargetd_lossless");
  const int pose_port = FreePort();
  const RetargetDaemonConfig config = LoopbackConfig(temp, pose_port, "skip_when_behind: false\n");
  EXPECT_FALSE(config.skip_when_behind);
  const Motion& walk = Walk();
  zmq::context_t context;
  PosePublisher publisher(context, pose_port);
  DaemonOnThread running(context, config);
  RetargetDaemon& daemon = running.daemon();
  ASSERT_NO_FATAL_FAILURE(WaitUntilSubscribed(context, publisher, daemon.control_endpoint()));
  ASSERT_TRUE(FirstScan(publisher, running.scans(), 0, walk.poses[0]));
  const int before = QueryStatus(context, daemon.control_endpoint())["frames_out"].get<int>();

  const int frames = static_cast<int>(walk.poses.size());
  for (int frame = 0; frame < frames; ++frame) publisher.Send(100 + frame, walk.poses[frame]);
  std::vector<std::int64_t> received;
  for (const auto deadline = Clock::now() + std::chrono::seconds(60);
       received.size() < static_cast<std::size_t>(frames) && Clock::now() < deadline;) {
    net::WireMessage message;
    if (!net::ReceiveMessage(running.scans(), &message)) continue;
    if (auto scan = net::DecodeScan(net::View(message)); scan && scan->stamp.frame_index >= 100)
      received.push_back(scan->stamp.frame_index);
  }
  std::vector<std::int64_t> expected(static_cast<std::size_t>(frames));
  std::iota(expected.begin(), expected.end(), 100);
  EXPECT_EQ(received, expected);
  const nlohmann::json status = QueryStatus(context, daemon.control_endpoint());
  EXPECT_EQ(status["skipped"].get<int>(), 0) << status.dump();
  EXPECT_EQ(status["frames_out"].get<int>(), before + frames) << status.dump();
}

// Recording both ways: when Run ends, a PLY per published frame (named by
// the source frame index) and animation.pc2 with every published frame,
// each identical to its scan message; no staging folder left behind.
TEST(RetargetDaemonTest, RecordsEveryPublishedFrameCompletelyWhenStopped) {
  TempFolder temp("retargetd_record");
  const int pose_port = FreePort();
  const RetargetDaemonConfig config =
      LoopbackConfig(temp, pose_port, "record:\n  folder: recorded\n  ply: true\n  pc2: true\n");
  const Motion& walk = Walk();
  zmq::context_t context;
  PosePublisher publisher(context, pose_port);
  std::vector<net::ScanMessage> scans;
  std::int64_t published = 0;
  {
    DaemonOnThread running(context, config);
    ASSERT_NO_FATAL_FAILURE(
        WaitUntilSubscribed(context, publisher, running.daemon().control_endpoint()));
    for (int frame = 0; frame < 4; ++frame) {
      std::optional<net::ScanMessage> scan;
      if (frame == 0) {
        scan = FirstScan(publisher, running.scans(), frame + 7, walk.poses[frame]);
      } else {
        publisher.Send(frame + 7, walk.poses[frame]);
        scan = ReceiveScanOf(running.scans(), frame + 7);
      }
      ASSERT_TRUE(scan) << "no scan of frame " << frame + 7;
      scans.push_back(std::move(*scan));
    }
    running.Stop();
    published = running.daemon().Status().frames_out;
    EXPECT_GE(published, 4);
    EXPECT_EQ(running.daemon().Status().recorded, published);
    EXPECT_EQ(running.daemon().Status().state, "stopped");
  }
  const fs::path folder = temp / "recorded";
  for (const auto& entry : fs::directory_iterator(folder)) {
    EXPECT_FALSE(entry.path().filename().string().starts_with(kStagingPrefix))
        << entry.path() << " left behind";
  }
  const PointCache cache = ReadPc2(folder / "animation.pc2");
  ASSERT_EQ(static_cast<std::int64_t>(cache.frames.size()), published);
  EXPECT_EQ(ReadMesh(folder / "rest.obj").V.rows(), walk.target.V.rows());
  // The first pose may have been deformed more than once: the PC2's last
  // four frames are the four poses.
  const std::size_t first = cache.frames.size() - scans.size();
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const Vertices sent = scans[k].vertices.cast<double>();
    EXPECT_LT((cache.frames[first + k] - sent).cwiseAbs().maxCoeff(), 1e-6) << "PC2 frame " << k;
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.ply", static_cast<int>(k) + 7);
    const Mesh ply = ReadMesh(folder / name);
    EXPECT_EQ(ply.F, walk.target.F) << name;
    EXPECT_LT((ply.V - sent).cwiseAbs().maxCoeff(), 1e-6) << name;
  }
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

// `scanimate retarget --config`: status on its control socket, scans out,
// SIGTERM exits 0 with the PC2 complete; a bad config exits 2 naming the key.
TEST(RetargetDaemonTest, TheProgramAnswersStatusAndStopsOnSigterm) {
  TempFolder temp("retargetd_program");
  const int pose_port = FreePort();
  const int publish_port = FreePort();
  const int control_port = FreePort();
  const std::string control = "tcp://127.0.0.1:" + std::to_string(control_port);
  const fs::path config = WriteFile(
      temp / "retarget.yaml",
      InputFiles(temp.path()) + "subscribe: tcp://127.0.0.1:" + std::to_string(pose_port) +
          "\npublish: tcp://127.0.0.1:" + std::to_string(publish_port) + "\ncontrol: " + control +
          "\nrecord:\n  folder: recorded\n  ply: false\n  pc2: true\n");
  zmq::context_t context;
  PosePublisher publisher(context, pose_port);
  zmq::socket_t scans(context, zmq::socket_type::sub);
  scans.set(zmq::sockopt::rcvtimeo, 100);
  scans.set(zmq::sockopt::linger, 0);
  scans.set(zmq::sockopt::subscribe, "scan");
  scans.connect("tcp://127.0.0.1:" + std::to_string(publish_port));

  const pid_t daemon =
      SpawnLogged({SCANIMATE_EXE, "retarget", "--config", config.string()}, temp / "log");
  ASSERT_GT(daemon, 0);
  nlohmann::json status;
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (status.is_null() && Clock::now() < deadline) status = QueryStatus(context, control);
  ASSERT_FALSE(status.is_null()) << ReadText(temp / "log");
  EXPECT_EQ(status["state"], "running") << status.dump();
  EXPECT_GT(status["startup_s"].get<double>(), 0.0);
  ASSERT_NO_FATAL_FAILURE(WaitUntilSubscribed(context, publisher, control));
  const Motion& walk = Walk();
  ASSERT_TRUE(FirstScan(publisher, scans, 0, walk.poses[0])) << ReadText(temp / "log");
  for (int frame = 1; frame < 3; ++frame) {
    publisher.Send(frame, walk.poses[frame]);
    ASSERT_TRUE(ReceiveScanOf(scans, frame)) << ReadText(temp / "log");
  }
  // `scanimate status` on the real daemon.
  const pid_t status_program = SpawnLogged(
      {SCANIMATE_EXE, "status", "--json", "--timeout-ms", "5000", "--retarget", control},
      temp / "status.json");
  ASSERT_EQ(WaitFor(status_program, std::chrono::seconds(30)), 0) << ReadText(temp / "status.json");
  const nlohmann::json studio =
      nlohmann::json::parse(ReadText(temp / "status.json"), nullptr, false);
  ASSERT_TRUE(studio.is_object()) << ReadText(temp / "status.json");
  EXPECT_EQ(studio["daemons"][0]["state"], "running") << studio.dump();
  const int published = studio["daemons"][0]["status"]["frames_out"].get<int>();
  EXPECT_GE(published, 3) << studio.dump();

  kill(daemon, SIGTERM);
  EXPECT_EQ(WaitFor(daemon, std::chrono::seconds(20)), 0) << ReadText(temp / "log");
  const std::string log = ReadText(temp / "log");
  EXPECT_THAT(log, HasSubstr("retarget: stopped"));
  EXPECT_THAT(log, HasSubstr("start-up"));
  EXPECT_EQ(static_cast<int>(ReadPc2(temp / "recorded" / "animation.pc2").frames.size()),
            published);

  const fs::path bad =
      WriteFile(temp / "bad.yaml", InputFiles(temp.path()) + "record:\n  folder: x\n  obj: 1\n");
  EXPECT_EQ(
      WaitFor(SpawnLogged({SCANIMATE_EXE, "retarget", "--config", bad.string()}, temp / "log"),
              std::chrono::seconds(30)),
      2);
  EXPECT_THAT(ReadText(temp / "log"), HasSubstr("bad.yaml:8: record.obj: unknown key"));
}

}  // namespace
}  // namespace scanimate::retarget
