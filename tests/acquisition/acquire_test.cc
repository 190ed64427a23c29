// The acquire daemon and the recorder as a studio runs them: real processes
// of the `scanimate` program, real ZeroMQ sockets on loopback, sessions
// replayed from files.
#include "scanimate/acquisition/acquire.h"

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <thread>
#include <zmq.hpp>

#include "scanimate/acquisition/recorder.h"
#include "scanimate/core/camera.h"
#include "scanimate/core/error.h"
#include "scanimate/core/image_codec.h"
#include "scanimate/core/session.h"
#include "scanimate/net/wire_socket.h"
#include "scanimate/sim/studio.h"
#include "scanimate/sync/frame_sets.h"
#include "testing/fake_gv_camera.h"
#include "testing/format_one_session.h"
#include "testing/input_error.h"
#include "testing/spawn.h"
#include "testing/temp_folder.h"

namespace scanimate::acquisition {
namespace {

namespace fs = std::filesystem;
using test_support::InputErrorOf;
using test_support::SpawnLogged;
using test_support::TempFolder;
using ::testing::AllOf;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;
using sync::FrameSet;
using sync::FrameSetAssembler;
using sync::SyncOptions;

// A free loopback TCP port (bound and released: good enough on a test host).
int FreePort() {
  zmq::context_t context;
  zmq::socket_t probe(context, zmq::socket_type::rep);
  probe.bind("tcp://127.0.0.1:*");
  const std::string endpoint = probe.get(zmq::sockopt::last_endpoint);
  return std::stoi(endpoint.substr(endpoint.rfind(':') + 1));
}

// A small simulated session, written once per test binary.
const fs::path& SimulatedSession() {
  static const fs::path folder = [] {
    const fs::path path =
        fs::temp_directory_path() / ("scanimate_acquire_session_" + std::to_string(getpid()));
    fs::remove_all(path);
    sim::PersonOptions person;
    person.target_triangles = 20000;
    sim::WalkOptions walk;
    walk.duration_s = 10;
    sim::SimulationOptions options;
    options.rig.width = 320;
    options.rig.height = 240;
    options.num_frames = 25;
    sim::StudioSimulation simulation(sim::GeneratePerson(person), sim::GenerateWalk(walk), options);
    sim::WriteSimulatedSession(simulation, path);
    return path;
  }();
  return folder;
}

struct SessionCleanup : ::testing::Environment {
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(
        fs::temp_directory_path() / ("scanimate_acquire_session_" + std::to_string(getpid())),
        ignored);
  }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new SessionCleanup);

// acquire.yaml for cameras [first, last] of the simulated session, replayed
// at the recorded rate, looped unless `loop` is false.
std::string ConfigText(const std::string& host, int publish_port, int control_port, int first,
                       int last, bool loop = true) {
  std::string text = "host: " + host + "\n";
  text += "publish: tcp://127.0.0.1:" + std::to_string(publish_port) + "\n";
  text += "control: tcp://127.0.0.1:" + std::to_string(control_port) + "\n";
  text += "watchdog_interval_s: 1\ncameras:\n";
  for (int c = first; c <= last; ++c) {
    const std::string name = "cam" + std::to_string(c);
    text += "  - name: " + name + "\n";
    text += "    uri: replay://" + SimulatedSession().string() + "?camera=" + std::to_string(c) +
            (loop ? "&loop=1" : "") + "\n";
    text += "    rig_index: " + std::to_string(c) + "\n";
    text +=
        "    background: " + (SimulatedSession() / "background" / (name + ".png")).string() + "\n";
  }
  return text;
}

fs::path WriteConfig(const fs::path& folder, const std::string& name, const std::string& text) {
  const fs::path file = folder / name;
  std::ofstream(file) << text;
  return file;
}

pid_t Spawn(const std::vector<std::string>& arguments) { return SpawnLogged(arguments, {}); }

// Kills and reaps a spawned process still running when the test leaves
// (an ASSERT failed before its SIGTERM), so no daemon outlives its test.
class ReapOnExit {
 public:
  explicit ReapOnExit(pid_t pid) : pid_(pid) {}
  ~ReapOnExit() {
    if (pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  ReapOnExit(const ReapOnExit&) = delete;
  ReapOnExit& operator=(const ReapOnExit&) = delete;

 private:
  pid_t pid_;
};

std::string ReadText(const fs::path& file) {
  std::ifstream in(file);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// A copy of the simulated session that tests may damage.
fs::path CopyOfSession(const fs::path& folder) {
  const fs::path copy = folder / "session";
  fs::copy(SimulatedSession(), copy, fs::copy_options::recursive);
  test_support::RewriteAsFormatOne(copy);  // the tests damage one frame's PNG file
  return copy;
}

// The frame file of the k-th listed frame of `camera`.
fs::path FrameFile(const fs::path& session, int camera, std::size_t k) {
  const SessionReader reader(session);
  char name[32];
  std::snprintf(name, sizeof name, "%06lld.png",
                static_cast<long long>(reader.frames(camera)[k].frame_index));
  return session / reader.info().cameras[camera] / "frames" / name;
}

// Waits (bounded) for a child to exit; returns its exit code, or -1.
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

TEST(AcquireConfigTest, ReadsAConfigAndNamesEveryBadKey) {
  TempFolder temp("acquire");
  const fs::path good =
      WriteConfig(temp.path(), "good.yaml", ConfigText("host-a", 5000, 5001, 0, 3));
  const AcquireConfig config = ReadAcquireConfig(good);
  EXPECT_EQ(config.host, "host-a");
  ASSERT_EQ(config.cameras.size(), 4u);
  EXPECT_EQ(config.cameras[2].name, "cam2");
  EXPECT_EQ(config.cameras[2].rig_index, 2);

  struct Bad {
    std::string text;
    std::string message;
  };
  const std::string camera =
      "cameras:\n  - name: cam0\n    uri: sim://?camera=0\n    background: plate.png\n";
  for (const Bad& bad : std::vector<Bad>{
           {"host: x\n", "cameras: missing"},
           {"camras: []\n", "camras: unknown key"},
           {"cameras: []\n", "cameras: expected a non-empty list"},
           {"cameras:\n  - name: cam0\n    background: p.png\n", "cameras[0].uri: missing"},
           {camera + "  - name: cam0\n    uri: sim://?camera=1\n    background: p.png\n",
            "cameras[1].name: 'cam0' appears twice"},
           {camera + "    trigger: sometimes\n",
            "cameras[0].trigger: 'sometimes' is not one of free_run, hardware, software"},
           {camera + "    exposure: 10\n", "cameras[0].exposure: unknown key"},
           {"publish: tcp://10.0.0.5:5550\n" + camera, "security.secret_key: needed"},
           {"silhouette:\n  method: magic\n" + camera, "silhouette.method: 'magic'"},
           {"preview:\n  quality: 101\n" + camera, "preview.quality: must be in 1..100"},
           {"cameras: [\n", "bad.yaml:"},
           // Endpoints: ZeroMQ would bind 99999 as 34463, -1 as 65535, 0 as any.
           {"publish: tcp://127.0.0.1:99999\n" + camera,
            "bad.yaml:1: publish: 'tcp://127.0.0.1:99999': the port must be in 1..65535"},
           {"publish: tcp://127.0.0.1:-1\n" + camera, "publish: 'tcp://127.0.0.1:-1': the port"},
           {"control: tcp://127.0.0.1:0\n" + camera, "control: 'tcp://127.0.0.1:0': the port"},
           {"publish: tcp://127.0.0.1\n" + camera, "publish: 'tcp://127.0.0.1' names no port"},
           {"publish: tcp://:5550\n" + camera, "names no host"},
           {"publish: garbage\n" + camera, "publish: 'garbage' is not an endpoint"},
           {"control: tcp://localhost:5551\n" + camera,
            "control: 'tcp://localhost:5551': the host 'localhost' must be an IP address"},
           {"publish: tcp://127.0.0.1:5000\ncontrol: tcp://127.0.0.1:5000\n" + camera,
            "bad.yaml:2: control: the same endpoint as publish"},
           // CURVE keys are named by this file's keys.
           {"security:\n  mode: curve\n" + camera,
            "security.secret_key: needed for security.mode curve"},
           {"publish: tcp://10.0.0.5:5550\nsecurity:\n  secret_key: k.key_secret\n" + camera,
            "security.authorised_keys: needed: tcp://10.0.0.5:5550 is not loopback"},
           // Numbers are finite and in range; the line is the value's own.
           {"watchdog_interval_s: .nan\n" + camera,
            "bad.yaml:1: watchdog_interval_s: '.nan' is not a finite number"},
           {camera + "    frame_rate: 1e400\n",
            "bad.yaml:5: cameras[0].frame_rate: '1e400' is out of range"},
           {camera + "    gain_db: 99\n", "bad.yaml:5: cameras[0].gain_db: must be in [-60, 60]"},
           {camera + "    width: 1e3\n", "cameras[0].width: '1e3' is not an integer"},
           // What the YAML parser lets through.
           {"host: a\nhost: b\n" + camera, "bad.yaml:2: host: appears twice in one map"},
           {"host: \"a\n" + camera, "bad.yaml:1: host: unterminated quote"},
       }) {
    const fs::path file = WriteConfig(temp.path(), "bad.yaml", bad.text);
    EXPECT_THAT(InputErrorOf([&] { ReadAcquireConfig(file); }),
                AllOf(HasSubstr("bad.yaml"), HasSubstr(bad.message)))
        << bad.text;
  }
  EXPECT_THAT(InputErrorOf([&] { ReadAcquireConfig(temp.path() / "absent.yaml"); }),
              HasSubstr("absent.yaml: missing"));
}

TEST(AcquireConfigTest, TheShippedDefaultConfigIsValid) {
  const AcquireConfig config = ReadAcquireConfig(fs::path(SCANIMATE_SOURCE_DIR) / "systemd" /
                                                 "etc" / "scanimate" / "acquire.yaml");
  EXPECT_EQ(config.cameras.size(), 1u);
  EXPECT_EQ(net::Resolve(config.publish, config.security.mode), net::SecurityMode::kCurve);
}

// Two acquire daemons, each with four of the eight cameras of a replayed
// session, feed one subscriber: every frame set arrives complete and in order.
TEST(AcquireDaemonTest, TwoDaemonsFeedOneSubscriberCompleteFrameSetsInOrder) {
  TempFolder temp("acquire");
  const int ports[4] = {FreePort(), FreePort(), FreePort(), FreePort()};
  const fs::path config_a =
      WriteConfig(temp.path(), "a.yaml", ConfigText("host-a", ports[0], ports[1], 0, 3));
  const fs::path config_b =
      WriteConfig(temp.path(), "b.yaml", ConfigText("host-b", ports[2], ports[3], 4, 7));

  zmq::context_t context;
  zmq::socket_t subscriber(context, zmq::socket_type::sub);
  subscriber.set(zmq::sockopt::subscribe, std::string(net::kSilhouetteTopic));
  subscriber.set(zmq::sockopt::rcvtimeo, 500);
  subscriber.connect("tcp://127.0.0.1:" + std::to_string(ports[0]));
  subscriber.connect("tcp://127.0.0.1:" + std::to_string(ports[2]));

  const pid_t a = Spawn({SCANIMATE_EXE, "acquire", "--config", config_a.string()});
  const ReapOnExit reap_a(a);
  const pid_t b = Spawn({SCANIMATE_EXE, "acquire", "--config", config_b.string()});
  const ReapOnExit reap_b(b);
  ASSERT_GT(a, 0);
  ASSERT_GT(b, 0);

  SyncOptions sync_options;
  sync_options.mode = SyncOptions::Mode::kDeviceTimestamps;
  sync_options.num_cameras = 8;
  sync_options.fps = 25;
  // Each daemon's replay starts when its process does, so one host's frames
  // trail the other's by the start-up difference, which a loaded machine
  // can stretch to seconds: wait up to 10 s of stream time for them.
  sync_options.deadline_periods = 250;
  FrameSetAssembler assembler(sync_options);
  std::vector<FrameSet> sets;
  net::DecodeStats stats;
  // A bound on failure only: the loop ends once 40 complete sets are in.
  const auto deadline = Clock::now() + std::chrono::seconds(90);
  // The replayed frames carry the session's host timestamps: the stream's
  // own clock (the newest host timestamp seen) drives the deadlines.
  std::int64_t stream_now_ns = 0;
  std::int64_t first_complete = -1;
  while (Clock::now() < deadline) {
    net::WireMessage message;
    if (net::ReceiveMessage(subscriber, &message)) {
      net::DecodeError error;
      const auto silhouette = net::DecodeSilhouette(net::View(message), &error);
      if (!silhouette) {
        stats.CountDropped(error);
        continue;
      }
      stats.CountDecoded();
      EXPECT_EQ(cv::countNonZero(silhouette->mask) > 0, true);
      stream_now_ns = std::max(stream_now_ns, silhouette->stamp.host_timestamp_ns);
      assembler.Push({silhouette->camera, silhouette->stamp, 0}, stream_now_ns);
    }
    for (FrameSet& set : assembler.Poll(stream_now_ns)) {
      if (first_complete < 0 && set.complete)
        first_complete = static_cast<std::int64_t>(sets.size());
      sets.push_back(std::move(set));
    }
    if (first_complete >= 0 && sets.size() >= static_cast<std::size_t>(first_complete) + 40) break;
  }
  // Status on the control socket while streaming.
  zmq::socket_t control(context, zmq::socket_type::req);
  control.set(zmq::sockopt::rcvtimeo, 30000);  // a bound on failure only
  control.connect("tcp://127.0.0.1:" + std::to_string(ports[1]));
  control.send(zmq::str_buffer("status"), zmq::send_flags::none);
  zmq::message_t reply;
  ASSERT_TRUE(control.recv(reply));
  const nlohmann::json status = nlohmann::json::parse(reply.to_string());
  EXPECT_EQ(status["host"], "host-a");
  ASSERT_EQ(status["cameras"].size(), 4u);
  EXPECT_EQ(status["cameras"][0]["state"], "streaming");
  EXPECT_GT(status["cameras"][0]["published"].get<int>(), 10);

  kill(a, SIGTERM);
  kill(b, SIGTERM);
  EXPECT_EQ(WaitFor(a, std::chrono::seconds(10)), 0) << "SIGTERM stops the daemon cleanly";
  EXPECT_EQ(WaitFor(b, std::chrono::seconds(10)), 0);

  EXPECT_EQ(stats.TotalDropped(), 0u) << stats.Summary();
  ASSERT_GE(first_complete, 0) << "no complete frame set arrived";
  ASSERT_GE(sets.size(), static_cast<std::size_t>(first_complete) + 40);
  // From the first complete set on (before it the second daemon was still
  // starting), every set is complete, one rig frame, in order.
  std::int64_t previous = -1;
  for (std::size_t s = static_cast<std::size_t>(first_complete);
       s < static_cast<std::size_t>(first_complete) + 40; ++s) {
    const FrameSet& set = sets[s];
    ASSERT_TRUE(set.complete) << "set " << s << " misses " << set.missing.size() << " camera(s)";
    const std::int64_t frame = set.members[0]->stamp.frame_index;
    for (const auto& member : set.members) EXPECT_EQ(member->stamp.frame_index, frame);
    EXPECT_TRUE(previous < 0 || frame == previous + 1)
        << "set " << s << ": frame " << frame << " after " << previous;
    previous = frame;
  }
}

// Queries a daemon's control socket; empty JSON when it does not answer.
nlohmann::json QueryStatus(zmq::context_t& context, int control_port) {
  zmq::socket_t control(context, zmq::socket_type::req);
  control.set(zmq::sockopt::rcvtimeo, 1000);
  control.set(zmq::sockopt::linger, 0);
  control.connect("tcp://127.0.0.1:" + std::to_string(control_port));
  control.send(zmq::str_buffer("status"), zmq::send_flags::none);
  zmq::message_t reply;
  if (!control.recv(reply)) return {};
  return nlohmann::json::parse(reply.to_string());
}

// Polls the daemon's status until `ready` says yes or `limit` passes.
nlohmann::json WaitForStatus(zmq::context_t& context, int control_port, std::chrono::seconds limit,
                             const std::function<bool(const nlohmann::json&)>& ready) {
  const auto deadline = Clock::now() + limit;
  nlohmann::json status;
  while (Clock::now() < deadline) {
    status = QueryStatus(context, control_port);
    if (!status.is_null() && ready(status)) return status;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return status;
}

// A real GigE Vision camera (Aravis's fake one) killed mid-stream: the
// daemon reports the loss on its control socket and streams again when the
// camera returns.
// The CPU time (user + system) a process has used so far, from /proc.
double ProcessCpuSeconds(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  const std::string text(std::istreambuf_iterator<char>(in), {});
  // Fields 14 and 15 (utime, stime), counted after the command's ")".
  std::istringstream fields(text.substr(text.rfind(')') + 2));
  std::string field;
  long long utime = 0, stime = 0;
  for (int k = 3; k <= 15 && fields >> field; ++k) {
    if (k == 14) utime = std::stoll(field);
    if (k == 15) stime = std::stoll(field);
  }
  return static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

// A replay that has played out answers Grab at once; the capture threads
// wait on it instead of spinning, which took the cores from the tracker.
TEST(AcquireDaemonTest, AReplayThatHasEndedLeavesTheCoresIdle) {
  TempFolder temp("acquire_ended");
  const int publish = FreePort(), control_port = FreePort();
  const fs::path config = WriteConfig(
      temp.path(), "a.yaml", ConfigText("host-a", publish, control_port, 0, 3, /*loop=*/false));
  const pid_t a = Spawn({SCANIMATE_EXE, "acquire", "--config", config.string()});
  const ReapOnExit reap(a);
  ASSERT_GT(a, 0);
  zmq::context_t context;
  zmq::socket_t control(context, zmq::socket_type::req);
  control.set(zmq::sockopt::rcvtimeo, 30000);  // a bound on failure only
  control.set(zmq::sockopt::req_relaxed, 1);
  control.connect("tcp://127.0.0.1:" + std::to_string(control_port));
  // The session is 1 s long; wait (bounded) until every camera has stopped.
  bool ended = false;
  for (const auto deadline = Clock::now() + std::chrono::seconds(60);
       !ended && Clock::now() < deadline;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    control.send(zmq::str_buffer("status"), zmq::send_flags::none);
    zmq::message_t reply;
    if (!control.recv(reply)) continue;
    const nlohmann::json status = nlohmann::json::parse(reply.to_string());
    ended = status["cameras"].size() == 4u;
    for (const auto& camera : status["cameras"]) ended = ended && camera["state"] == "stopped";
  }
  ASSERT_TRUE(ended) << "the replay did not end";
  const double before = ProcessCpuSeconds(a);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const double used = ProcessCpuSeconds(a) - before;
  // Four spinning threads take whatever cores are free: seconds here, and
  // still a large share on a loaded machine; waiting, almost nothing.
  EXPECT_LT(used, 0.3) << "CPU seconds in 2 s after the replay ended";
  kill(a, SIGTERM);
  EXPECT_EQ(WaitFor(a, std::chrono::seconds(10)), 0);
}

TEST(AcquireDaemonTest, ReportsALostGigECameraAndRecoversWhenItReturns) {
  const std::string program = test_support::FindFakeCamera();
  if (program.empty()) GTEST_SKIP() << "arv-fake-gv-camera-0.8 is not installed (aravis-tools)";
  TempFolder temp("acquire");
  const std::string serial = "ACQ" + std::to_string(getpid());
  test_support::FakeGvCamera camera(program, serial);
  camera.Start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  if (!camera.Running())
    GTEST_SKIP() << "the fake camera exited at once (GVCP port 3956 on 127.0.0.1 in use?)";
  // The fake camera's 512x512 test pattern over a plain grey plate.
  const fs::path plate = temp.path() / "plate.png";
  WriteImageFile(plate, cv::Mat(512, 512, CV_8UC3, cv::Scalar::all(128)));
  const int publish_port = FreePort(), control_port = FreePort();
  const fs::path config =
      WriteConfig(temp.path(), "gige.yaml",
                  "host: gige\npublish: tcp://127.0.0.1:" + std::to_string(publish_port) +
                      "\ncontrol: tcp://127.0.0.1:" + std::to_string(control_port) +
                      "\ncameras:\n  - name: cam0\n    uri: aravis://Aravis-Fake-" + serial +
                      "\n    background: " + plate.string() + "\n    frame_rate: 20\n");
  const pid_t daemon = Spawn({SCANIMATE_EXE, "acquire", "--config", config.string()});
  const ReapOnExit reap_daemon(daemon);
  ASSERT_GT(daemon, 0);
  zmq::context_t context;
  auto camera_state = [](const nlohmann::json& status) {
    return status["cameras"][0]["state"].get<std::string>();
  };
  // At 20 fps a working stream publishes 30 frames in a few seconds; one
  // sent to an interface nobody listens on gets none (or one, by luck, in
  // 15 s), so the generous bound still tells them apart.
  const nlohmann::json streaming =
      WaitForStatus(context, control_port, std::chrono::seconds(30), [&](const auto& s) {
        return camera_state(s) == "streaming" &&
               s["cameras"][0]["published"].template get<int>() >= 30;
      });
  ASSERT_FALSE(streaming.is_null()) << "the daemon did not answer";
  ASSERT_EQ(camera_state(streaming), "streaming") << streaming.dump();
  ASSERT_GE(streaming["cameras"][0]["published"].get<int>(), 30) << streaming.dump();
  EXPECT_THAT(streaming["cameras"][0]["stream_destination"].get<std::string>(),
              testing::StartsWith("lo 127.0.0.1:"))
      << streaming.dump();

  camera.Kill();
  const nlohmann::json lost =
      WaitForStatus(context, control_port, std::chrono::seconds(30),
                    [&](const auto& s) { return camera_state(s) != "streaming"; });
  EXPECT_THAT(camera_state(lost), testing::AnyOf("disconnected", "reconnecting")) << lost.dump();
  EXPECT_FALSE(lost["cameras"][0]["last_error"].get<std::string>().empty()) << lost.dump();
  const int published_before = lost["cameras"][0]["published"].get<int>();

  camera.Start();
  const nlohmann::json back =
      WaitForStatus(context, control_port, std::chrono::seconds(45), [&](const auto& s) {
        return camera_state(s) == "streaming" &&
               s["cameras"][0]["published"].template get<int>() >= published_before + 30;
      });
  EXPECT_EQ(camera_state(back), "streaming") << back.dump();
  EXPECT_GE(back["cameras"][0]["published"].get<int>(), published_before + 30) << back.dump();
  EXPECT_GE(back["cameras"][0]["reconnects"].get<int>(), 1) << back.dump();

  kill(daemon, SIGTERM);
  EXPECT_EQ(WaitFor(daemon, std::chrono::seconds(15)), 0);
}

// One camera's damaged frames (a truncated PNG in cam1, a missing one in
// cam2) are those cameras' state: the daemon keeps running (it once
// aborted), the other cameras keep streaming, and the status names the
// damaged frame.
TEST(AcquireDaemonTest, ADamagedFrameIsThatCamerasErrorAndTheOthersStream) {
  TempFolder temp("acquire");
  const fs::path session = CopyOfSession(temp.path());
  const fs::path truncated = FrameFile(session, 1, 3), missing = FrameFile(session, 2, 4);
  fs::resize_file(truncated, fs::file_size(truncated) / 2);
  fs::remove(missing);
  const int publish_port = FreePort(), control_port = FreePort();
  std::string text = ConfigText("host-a", publish_port, control_port, 0, 3);
  for (std::size_t at; (at = text.find(SimulatedSession().string())) != std::string::npos;)
    text.replace(at, SimulatedSession().string().size(), session.string());
  const fs::path config = WriteConfig(temp.path(), "a.yaml", text);
  const pid_t daemon = Spawn({SCANIMATE_EXE, "acquire", "--config", config.string()});
  const ReapOnExit reap_daemon(daemon);
  ASSERT_GT(daemon, 0);
  zmq::context_t context;
  auto error_of = [](const nlohmann::json& status, int c) {
    return status["cameras"][c]["last_error"].get<std::string>();
  };
  const nlohmann::json status =
      WaitForStatus(context, control_port, std::chrono::seconds(40), [&](const auto& s) {
        return error_of(s, 1).find(truncated.filename().string()) != std::string::npos &&
               error_of(s, 2).find(missing.filename().string()) != std::string::npos &&
               s["cameras"][0]["published"].template get<int>() > 30 &&
               s["cameras"][3]["published"].template get<int>() > 30;
      });
  ASSERT_FALSE(status.is_null()) << "the daemon did not answer";
  EXPECT_THAT(error_of(status, 1), AllOf(HasSubstr("cam1/frames/" + truncated.filename().string()),
                                         HasSubstr("cannot be decoded")))
      << status.dump();
  EXPECT_THAT(error_of(status, 2),
              AllOf(HasSubstr("cam2/frames/" + missing.filename().string()), HasSubstr("missing")))
      << status.dump();
  EXPECT_EQ(status["cameras"][1]["state"], "stopped") << "a replay stops at a damaged frame";
  EXPECT_GT(status["cameras"][0]["published"].get<int>(), 30) << "cam0 kept streaming";
  EXPECT_GT(status["cameras"][3]["published"].get<int>(), 30) << "cam3 kept streaming";
  EXPECT_EQ(status["cameras"][0]["state"], "streaming");
  EXPECT_EQ(error_of(status, 0), "");
  kill(daemon, SIGTERM);
  EXPECT_EQ(WaitFor(daemon, std::chrono::seconds(10)), 0)
      << "the daemon survived and stops cleanly";
}

// A plate of another size than the camera's frames is a config error at
// start-up (exit 2 naming the key), not an abort.
TEST(AcquireDaemonTest, APlateOfTheWrongSizeIsRefusedAtStartUp) {
  TempFolder temp("acquire");
  const fs::path plate = temp.path() / "small.png";
  WriteImageFile(plate, cv::Mat(100, 120, CV_8UC3, cv::Scalar::all(128)));
  std::string text = ConfigText("host-a", FreePort(), FreePort(), 0, 1);
  const std::string cam1_plate = (SimulatedSession() / "background" / "cam1.png").string();
  text.replace(text.find(cam1_plate), cam1_plate.size(), plate.string());
  const fs::path config = WriteConfig(temp.path(), "a.yaml", text);
  const fs::path log = temp.path() / "log.txt";
  const pid_t daemon = SpawnLogged({SCANIMATE_EXE, "acquire", "--config", config.string()}, log);
  const ReapOnExit reap_daemon(daemon);
  ASSERT_GT(daemon, 0);
  EXPECT_EQ(WaitFor(daemon, std::chrono::seconds(30)), 2);
  EXPECT_THAT(ReadText(log), AllOf(HasSubstr("a.yaml: cameras[1].background: " + plate.string() +
                                             " is 120x100, camera cam1 delivers 320x240")));
}

// Garbage on the control port (HTTP text, random bytes) does not stall it:
// the next status request is answered (a REP socket there threw EFSM). The
// bound is on failure only, generous for a loaded machine: it no longer
// tells a socket that answers in seconds from one that answers at once.
TEST(AcquireDaemonTest, TheControlSocketStillAnswersAfterGarbage) {
  TempFolder temp("acquire");
  const int control_port = FreePort();
  const fs::path config =
      WriteConfig(temp.path(), "a.yaml", ConfigText("host-a", FreePort(), control_port, 0, 0));
  const pid_t daemon = Spawn({SCANIMATE_EXE, "acquire", "--config", config.string()});
  const ReapOnExit reap_daemon(daemon);
  ASSERT_GT(daemon, 0);
  zmq::context_t context;
  ASSERT_FALSE(WaitForStatus(context, control_port, std::chrono::seconds(30), [](const auto& s) {
                 return !s.is_null();
               }).is_null());
  std::mt19937 random(15);
  std::string noise(100 * 1024, '\0');
  for (char& c : noise) c = static_cast<char>(random());
  std::vector<int> garbage;
  for (const std::string& bytes :
       {std::string("GET /status HTTP/1.1\r\nHost: capture\r\n\r\n"), noise}) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_port = htons(static_cast<std::uint16_t>(control_port));
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
    (void)!::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    garbage.push_back(fd);  // left open while the next request is asked
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  zmq::socket_t control(context, zmq::socket_type::req);
  control.set(zmq::sockopt::rcvtimeo, 20000);
  control.set(zmq::sockopt::linger, 0);
  control.connect("tcp://127.0.0.1:" + std::to_string(control_port));
  control.send(zmq::str_buffer("status"), zmq::send_flags::none);
  zmq::message_t reply;
  ASSERT_TRUE(control.recv(reply)) << "no answer within 20 s after garbage";
  EXPECT_EQ(nlohmann::json::parse(reply.to_string())["host"], "host-a");
  // An unknown request is answered, briefly, not echoed whole.
  control.send(zmq::buffer(std::string(5000, 'x')), zmq::send_flags::none);
  ASSERT_TRUE(control.recv(reply));
  EXPECT_THAT(reply.to_string(), HasSubstr("unknown request 'xxxx"));
  EXPECT_LT(reply.size(), 200u);
  for (int fd : garbage) ::close(fd);
  kill(daemon, SIGTERM);
  EXPECT_EQ(WaitFor(daemon, std::chrono::seconds(10)), 0);
}

// The recorder killed with SIGKILL leaves every completed frame readable.
TEST(RecorderTest, SurvivesSigkillWithEveryCompletedFrameReadable) {
  TempFolder temp("record");
  const fs::path config =
      WriteConfig(temp.path(), "a.yaml", ConfigText("host-a", FreePort(), FreePort(), 0, 3));
  const fs::path session = temp.path() / "recorded";
  const pid_t recorder = Spawn({SCANIMATE_EXE, "record", "--config", config.string(), "--out",
                                session.string(), "--no-disk-check"});
  ASSERT_GT(recorder, 0);
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < deadline) {
    std::error_code ec;
    if (fs::exists(session / "cam3" / "timestamps.csv", ec) &&
        fs::file_size(session / "cam3" / "timestamps.csv", ec) > 300) {
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(recorder, SIGKILL);
  waitpid(recorder, nullptr, 0);
  const SessionReader reader(session);
  EXPECT_TRUE(reader.info().has_masks);
  std::size_t frames = 0;
  for (int c = 0; c < reader.num_cameras(); ++c) {
    for (std::size_t k = 0; k < reader.frames(c).size(); ++k) {
      EXPECT_NO_THROW(reader.ReadFrame(c, k));
      EXPECT_NO_THROW(reader.ReadMask(c, k));
      ++frames;
    }
  }
  EXPECT_GT(frames, 20u);
}

TEST(RecorderTest, RecordsFramesAndRefusesADiskThatCannotKeepUp) {
  TempFolder temp("record");
  const AcquireConfig config = ReadAcquireConfig(
      WriteConfig(temp.path(), "a.yaml", ConfigText("host-a", FreePort(), FreePort(), 0, 1)));
  std::atomic<bool> stop{false};
  RecordOptions options;
  options.output_folder = temp.path() / "session";
  options.frames = 5;
  const RecordSummary summary = Record(config, options, stop);
  EXPECT_EQ(summary.frames, 10);
  EXPECT_GT(summary.disk.measured_mb_s, 0);
  const SessionReader reader(options.output_folder);
  ASSERT_EQ(reader.frames(1).size(), 5u);
  // The recorded frames are the replayed ones.
  const SessionReader source(SimulatedSession());
  EXPECT_EQ(cv::norm(reader.ReadFrame(1, 2), source.ReadFrame(1, 2), cv::NORM_INF), 0);
  EXPECT_EQ(reader.frames(1)[2], source.frames(1)[2]);

  // A calibration file that is not there is named before anything is written.
  RecordOptions no_calibration = options;
  no_calibration.output_folder = temp.path() / "no-calibration";
  no_calibration.calibration = temp.path() / "absent-calibration.yaml";
  EXPECT_THAT(InputErrorOf([&] { Record(config, no_calibration, stop); }),
              HasSubstr("absent-calibration.yaml: missing"));
  EXPECT_FALSE(fs::exists(no_calibration.output_folder));

  // A rig of 100 000 fps is more than any disk here writes.
  options.output_folder = temp.path() / "too-fast";
  options.assumed_fps = 1000;
  AcquireConfig fast = config;
  for (AcquireCameraConfig& camera : fast.cameras) camera.settings.frame_rate = 1000;
  for (int copies = 0; copies < 6; ++copies)
    fast.cameras.insert(fast.cameras.end(), config.cameras.begin(), config.cameras.end());
  for (std::size_t c = 0; c < fast.cameras.size(); ++c) {
    fast.cameras[c].name = "cam" + std::to_string(c);
    fast.cameras[c].rig_index = static_cast<int>(c);
    fast.cameras[c].settings.frame_rate = 1000;
  }
  options.assumed_fps = 1000;
  const std::string error = InputErrorOf([&] { Record(fast, options, stop); });
  if (error.find("refusing to record") == std::string::npos) {
    GTEST_SKIP() << "this disk keeps up even with 14 cameras at 1000 fps: " << error;
  }
  EXPECT_THAT(error, AllOf(HasSubstr("MB/s"), HasSubstr("refusing to record")));
  EXPECT_FALSE(fs::exists(options.output_folder / "session.yaml"));
}

// Validate first, create last: every bad input of `record` is refused
// (exit 2, one line naming it) before a camera opens or a folder appears.
TEST(RecorderTest, RefusesBadInputsBeforeCreatingAnything) {
  TempFolder temp("record");
  const fs::path config =
      WriteConfig(temp.path(), "a.yaml", ConfigText("host-a", FreePort(), FreePort(), 0, 1));
  // A calibration of the two cameras, then three broken ones.
  Calibration calibration;
  for (const char* name : {"cam0", "cam1"}) {
    scanimate::Camera camera;
    camera.name = name;
    camera.intrinsics.width = 320;
    camera.intrinsics.height = 240;
    camera.intrinsics.fx = camera.intrinsics.fy = 300;
    camera.intrinsics.cx = 159.5;
    camera.intrinsics.cy = 119.5;
    calibration.cameras.push_back(camera);
  }
  const fs::path good = temp.path() / "calibration.yaml";
  WriteCalibration(good, calibration);
  const std::string text = ReadText(good);
  const fs::path truncated = temp.path() / "truncated.yaml";
  std::ofstream(truncated) << text.substr(0, text.size() / 2);
  std::string scaled = text;
  // R = diag(2, 1, 1): not a rotation.
  const std::size_t r = scaled.find("data: [ 1.", scaled.find("R: !!opencv-matrix"));
  ASSERT_NE(r, std::string::npos) << text;
  scaled.replace(r, 10, "data: [ 2.");
  const fs::path not_rotation = temp.path() / "scaled.yaml";
  std::ofstream(not_rotation) << scaled;
  const fs::path png = temp.path() / "plate.png";
  WriteImageFile(png, cv::Mat(8, 8, CV_8UC3, cv::Scalar::all(1)));
  calibration.cameras.pop_back();
  const fs::path one_camera = temp.path() / "one-camera.yaml";
  WriteCalibration(one_camera, calibration);

  const fs::path out = temp.path() / "session";
  struct Case {
    std::vector<std::string> arguments;
    std::string message;
  };
  for (const Case& bad : std::vector<Case>{
           {{"--duration", "nan"}, "--duration"},
           {{"--duration", "1e400"}, "--duration"},
           {{"--frames", "-1"}, "--frames"},
           {{"--calibration", truncated.string()}, "truncated.yaml"},
           {{"--calibration", not_rotation.string()}, "R: not a rotation"},
           {{"--calibration", png.string()}, "plate.png"},
           {{"--calibration", one_camera.string()}, "one-camera.yaml: has no camera 'cam1'"},
       }) {
    std::vector<std::string> arguments = {SCANIMATE_EXE,    "record", "--config",
                                          config.string(),  "--out",  out.string(),
                                          "--no-disk-check"};
    arguments.insert(arguments.end(), bad.arguments.begin(), bad.arguments.end());
    const fs::path log = temp.path() / "log.txt";
    EXPECT_EQ(WaitFor(SpawnLogged(arguments, log), std::chrono::seconds(60)), 2)
        << bad.arguments[1] << ": " << ReadText(log);
    EXPECT_THAT(ReadText(log), HasSubstr(bad.message)) << bad.arguments[1];
    EXPECT_FALSE(fs::exists(out)) << bad.arguments[1] << " left " << out;
  }
  // An unusable --out is named before the config is even read.
  const fs::path log = temp.path() / "log.txt";
  EXPECT_EQ(WaitFor(SpawnLogged({SCANIMATE_EXE, "record", "--config", "/nonexistent.yaml", "--out",
                                 "/proc/scanimate-session"},
                                log),
                    std::chrono::seconds(30)),
            2);
  EXPECT_THAT(ReadText(log), HasSubstr("--out"));
  // The good calibration is stored with the session.
  std::atomic<bool> stop{false};
  RecordOptions options;
  options.output_folder = out;
  options.frames = 2;
  options.check_disk = false;
  options.calibration = good;
  Record(ReadAcquireConfig(config), options, stop);
  EXPECT_EQ(ReadCalibration(SessionReader(out).calibration_file()).cameras.size(), 2u);
}

// A camera that fails (a replay at a damaged frame) ends its own part, not
// the recording: the others record on and the summary names the failure.
TEST(RecorderTest, ADamagedFrameIsReportedAndTheRecordingGoesOn) {
  TempFolder temp("record");
  const fs::path session = CopyOfSession(temp.path());
  const fs::path truncated = FrameFile(session, 1, 3);
  fs::resize_file(truncated, fs::file_size(truncated) / 2);
  std::string text = ConfigText("host-a", FreePort(), FreePort(), 0, 1);
  for (std::size_t at; (at = text.find(SimulatedSession().string())) != std::string::npos;)
    text.replace(at, SimulatedSession().string().size(), session.string());
  const AcquireConfig config = ReadAcquireConfig(WriteConfig(temp.path(), "a.yaml", text));
  std::atomic<bool> stop{false};
  RecordOptions options;
  options.output_folder = temp.path() / "recorded";
  options.frames = 12;  // a count, not a duration: the same on a loaded machine
  options.check_disk = false;
  const RecordSummary summary = Record(config, options, stop);
  ASSERT_EQ(summary.camera_errors.size(), 1u);
  EXPECT_THAT(
      summary.camera_errors[0],
      AllOf(HasSubstr("cam1: "), HasSubstr("cam1/frames/" + truncated.filename().string())));
  const SessionReader reader(options.output_folder);
  EXPECT_EQ(reader.frames(0).size(), 12u) << "cam0 recorded on";
  EXPECT_EQ(reader.frames(1).size(), 3u) << "cam1's frames before the damaged one";
}

}  // namespace
}  // namespace scanimate::acquisition
