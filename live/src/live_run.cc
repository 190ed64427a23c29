#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>
#include <zmq.hpp>

#include <spdlog/spdlog.h>

#include "daemon_process.h"
#include "live_configs.h"
#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/output_location.h"
#include "scanimate/core/session.h"
#include "scanimate/live/live.h"
#include "scanimate/live/preview.h"
#include "scanimate/net/studio_status.h"
#include "scanimate/net/wire.h"
#include "scanimate/net/wire_socket.h"
#include "scanimate/retarget/scan_recorder.h"
#include "scanimate/tracking/bvh.h"
#include "scanimate/tracking/motion_clip.h"
#include "scanimate/tracking/template_body.h"
#include "scanimate/tracking/track_session.h"
#include "scanimate/tracking/tracker.h"

namespace scanimate::live {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using internal::DaemonProcess;

namespace {

std::int64_t RealtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double Percentile(std::vector<double> values, double fraction) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const double position = fraction * static_cast<double>(values.size() - 1);
  const auto below = static_cast<std::size_t>(std::floor(position));
  const std::size_t above = std::min(below + 1, values.size() - 1);
  return values[below] + (position - static_cast<double>(below)) * (values[above] - values[below]);
}

void RequireFile(const fs::path& file, const char* what) {
  std::error_code error;
  if (!fs::is_regular_file(file, error))
    throw InputError(file.string() + ": " + what + " is missing (or not a file)");
}

// One daemon of the run: its process and how to ask it for its status.
struct Daemon {
  std::unique_ptr<DaemonProcess> process;
  net::StatusTarget target;
};

Daemon MakeDaemon(const LiveOptions& o, net::DaemonKind kind, const std::string& name,
                  const std::string& subcommand, const fs::path& config, int control_port) {
  Daemon daemon;
  daemon.process = std::make_unique<DaemonProcess>(
      name, std::vector<std::string>{o.program.string(), subcommand, "--config", config.string()},
      o.out / "logs" / (name + ".log"));
  daemon.target.kind = kind;
  daemon.target.label = name;
  daemon.target.endpoint = internal::LoopbackEndpoint(control_port);
  return daemon;
}

// The daemon's status answer, or "" when it gives none within `wait` (a
// daemon answers between frames: the tracker's can take a second).
std::string AskStatus(zmq::context_t& context, const Daemon& daemon,
                      std::chrono::milliseconds wait = std::chrono::milliseconds(300)) {
  const std::vector<net::DaemonAnswer> answers = net::QueryDaemons(context, {daemon.target}, wait);
  return answers.front().reachable ? answers.front().reply : std::string();
}

std::runtime_error ExitedEarly(DaemonProcess& process) {
  return std::runtime_error(process.name() + " exited (code " +
                            std::to_string(process.exit_code().value_or(-1)) +
                            ") before the run ended; its log " + process.log().string() +
                            " ends: " + process.LastLogLine());
}

// Waits until the daemon answers `status` (it answers once its loop turns).
void WaitUntilAnswering(zmq::context_t& context, Daemon& daemon, double timeout_s,
                        const std::atomic<bool>* stop) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    if (stop && stop->load()) throw std::runtime_error("stopped while the daemons started");
    if (!daemon.process->Running()) throw ExitedEarly(*daemon.process);
    if (!AskStatus(context, daemon).empty()) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  throw std::runtime_error(daemon.process->name() + " did not answer within " +
                           std::to_string(static_cast<int>(timeout_s)) + " s; its log " +
                           daemon.process->log().string() +
                           " ends: " + daemon.process->LastLogLine());
}

zmq::socket_t Subscriber(zmq::context_t& context, int port, const char* topic) {
  zmq::socket_t socket(context, zmq::socket_type::sub);
  socket.set(zmq::sockopt::linger, 0);
  socket.set(zmq::sockopt::rcvhwm, 10000);
  socket.set(zmq::sockopt::subscribe, topic);
  socket.connect(internal::LoopbackEndpoint(port));
  return socket;
}

nlohmann::json ParsedOrNull(const std::string& text) {
  if (text.empty()) return nullptr;
  nlohmann::json parsed = nlohmann::json::parse(text, nullptr, false);
  return parsed.is_discarded() ? nlohmann::json(nullptr) : parsed;
}

// Frames an acquire daemon's status says its cameras published (0 when
// the answer is not one).
std::int64_t PublishedFrames(const nlohmann::json& status) {
  std::int64_t published = 0;
  if (!status.is_object() || !status.contains("cameras") || !status["cameras"].is_array()) return 0;
  for (const nlohmann::json& camera : status["cameras"]) {
    if (camera.is_object() && camera.contains("published") && camera["published"].is_number())
      published += camera["published"].get<std::int64_t>();
  }
  return published;
}

}  // namespace

bool LiveOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  if (program.empty()) return fail("program: the scanimate executable is not given");
  if (session.empty()) return fail("session is not given");
  if (tracked.empty()) return fail("tracked: a `scanimate track` output folder is not given");
  if (scan.empty()) return fail("scan is not given");
  if (correspondences.empty()) return fail("correspondences are not given");
  if (out.empty()) return fail("out is not given");
  if (hosts < 1 || hosts > 5) return fail("hosts must be 1..5, not " + std::to_string(hosts));
  if (port_base < 1024 || port_base > 65535 - 21)
    return fail("port_base must be 1024..65514, not " + std::to_string(port_base));
  if (!(lead_s >= 0.5 && lead_s <= 4.0))
    return fail("lead_s must be 0.5..4 (the acquire daemons wait 5 s for a first frame)");
  if (tracker_threads < 1 || tracker_threads > 256) return fail("tracker_threads must be 1..256");
  if (!(tracker_budget_ms >= 0 && tracker_budget_ms <= 60000))
    return fail("tracker_budget_ms must be 0..60000");
  if (retarget_threads < 0 || retarget_threads > 256)
    return fail("retarget_threads must be 0..256");
  if (preview_camera < 0) return fail("preview_camera must not be negative");
  if (!(drain_s > 0 && drain_s <= 600)) return fail("drain_s must be in (0, 600]");
  if (!(startup_timeout_s > 0 && startup_timeout_s <= 3600))
    return fail("startup_timeout_s must be in (0, 3600]");
  if (!crash.daemon.empty()) {
    if (crash.daemon != "acquire" && crash.daemon != "tracker" && crash.daemon != "retarget")
      return fail("crash: the daemon must be acquire, tracker or retarget, not '" + crash.daemon +
                  "'");
    if (!(crash.at_s >= 0 && crash.at_s < 3600)) return fail("crash: the time must be 0..3600 s");
  }
  return true;
}

std::string LiveReport::ToJson() const {
  nlohmann::json j;
  j["frames"] = frames;
  j["scans"] = scans;
  j["dropped"] = dropped;
  j["lossless"] = lossless;
  j["in_order"] = in_order;
  j["fps"] = fps;
  j["latency_median_ms"] = latency_median_ms;
  j["latency_p95_ms"] = latency_p95_ms;
  j["latency_max_ms"] = latency_max_ms;
  j["mpjpe_mm"] = has_ground_truth ? nlohmann::json(mpjpe_mm) : nlohmann::json(nullptr);
  j["worst_frame_mm"] = has_ground_truth ? nlohmann::json(worst_frame_mm) : nlohmann::json(nullptr);
  j["tracked_frames"] = tracked_frames;
  j["scan_vertices"] = scan_vertices;
  j["scan_triangles"] = scan_triangles;
  j["retarget_startup_s"] = retarget_startup_s;
  j["wall_s"] = wall_s;
  j["restarts"] = restarts;
  j["resume_s"] = resume_s >= 0 ? nlohmann::json(resume_s) : nlohmann::json(nullptr);
  j["preview_codec"] = preview_codec;
  j["preview_note"] = preview_note;
  j["tracker_status"] = ParsedOrNull(tracker_status);
  j["retarget_status"] = ParsedOrNull(retarget_status);
  nlohmann::json acquire = nlohmann::json::array();
  for (const std::string& status : acquire_status) acquire.push_back(ParsedOrNull(status));
  j["acquire_status"] = acquire;
  return j.dump(2);
}

LiveReport RunLive(const LiveOptions& o, const std::atomic<bool>* stop) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("live: " + why);
  auto stopped = [stop] { return stop != nullptr && stop->load(); };

  // ---- inputs, checked before anything starts
  const SessionReader session(o.session);
  const SessionInfo& info = session.info();
  const int num_cameras = session.num_cameras();
  if (o.preview_camera >= num_cameras) {
    throw InputError("live: preview camera " + std::to_string(o.preview_camera) +
                     " is not in the session (it has " + std::to_string(num_cameras) + ")");
  }
  if (o.hosts > num_cameras) {
    throw InputError("live: " + std::to_string(o.hosts) + " acquire hosts for " +
                     std::to_string(num_cameras) + " cameras");
  }
  std::set<std::int64_t> frame_indices;
  std::int64_t first_ns = 0, last_ns = 0;
  bool any = false;
  for (int camera = 0; camera < num_cameras; ++camera) {
    for (const FrameStamp& stamp : session.frames(camera)) {
      frame_indices.insert(stamp.frame_index);
      first_ns = any ? std::min(first_ns, stamp.host_timestamp_ns) : stamp.host_timestamp_ns;
      last_ns = any ? std::max(last_ns, stamp.host_timestamp_ns) : stamp.host_timestamp_ns;
      any = true;
    }
  }
  if (!any) throw InputError(o.session.string() + ": the session holds no frames");
  const fs::path shape_file = o.tracked / "shape.json";
  const fs::path template_file = o.tracked / "template_reference.obj";
  RequireFile(shape_file, "the performer's shape (a `scanimate track` output's shape.json)");
  RequireFile(template_file, "the tracked template (a `scanimate track` output's)");
  RequireFile(o.scan, "the scan");
  RequireFile(o.correspondences, "the correspondences");
  RequireFile(o.program, "the scanimate program");
  const tracking::PerformerShape shape = tracking::ReadPerformerShape(shape_file);
  const Mesh scan = ReadMesh(o.scan);
  CheckOutputLocation(o.out, "--out");
  if (fs::exists(o.out) && !fs::is_empty(o.out))
    throw InputError(o.out.string() + ": holds an earlier run; give an empty or new folder");
  fs::create_directories(o.out / "config");
  fs::create_directories(o.out / "logs");

  LiveReport report;
  report.frames = static_cast<std::int64_t>(frame_indices.size());
  report.lossless = o.lossless;
  report.scan_vertices = static_cast<int>(scan.V.rows());
  report.scan_triangles = static_cast<int>(scan.F.rows());
  report.has_ground_truth =
      session.has_ground_truth() && fs::exists(session.GroundTruthPath("joints.csv"));

  // ---- ports and configs
  const int tracker_publish = o.port_base + 10, tracker_control = o.port_base + 11;
  const int retarget_publish = o.port_base + 20, retarget_control = o.port_base + 21;
  std::vector<internal::AcquireHost> hosts(static_cast<std::size_t>(o.hosts));
  internal::TrackerPorts tracker_ports{{}, tracker_publish, tracker_control};
  for (int k = 0; k < o.hosts; ++k) {
    internal::AcquireHost& host = hosts[static_cast<std::size_t>(k)];
    host.host = "capture-" + std::to_string(k);
    host.publish_port = o.port_base + 2 * k;
    host.control_port = o.port_base + 2 * k + 1;
    for (int camera = k * num_cameras / o.hosts; camera < (k + 1) * num_cameras / o.hosts; ++camera)
      host.cameras.push_back(camera);
    tracker_ports.subscribe.push_back(host.publish_port);
  }
  const fs::path config = o.out / "config";
  internal::WriteTextFile(
      config / "track.yaml",
      internal::TrackConfigText(tracker_ports, session.calibration_file(), shape_file, info.fps,
                                o.tracker_threads, o.tracker_budget_ms, !o.lossless,
                                config / "track-state"));
  internal::WriteTextFile(
      config / "retarget.yaml",
      internal::RetargetConfigText({tracker_publish, retarget_publish, retarget_control,
                                    template_file, o.scan, o.correspondences, o.retarget_threads,
                                    !o.lossless, config / "retarget-setup.cache"}));

  zmq::context_t context;
  Daemon retargeter = MakeDaemon(o, net::DaemonKind::kRetarget, "retarget", "retarget",
                                 config / "retarget.yaml", retarget_control);
  Daemon tracker = MakeDaemon(o, net::DaemonKind::kTracker, "tracker", "track",
                              config / "track.yaml", tracker_control);
  std::vector<Daemon> acquirers;
  auto all = [&] {
    std::vector<Daemon*> daemons;
    for (Daemon& a : acquirers) daemons.push_back(&a);
    daemons.push_back(&tracker);
    daemons.push_back(&retargeter);
    return daemons;
  };
  // However the run ends, no daemon outlives it (DaemonProcess kills on
  // destruction; this stops them politely first).
  struct StopAll {
    std::function<std::vector<Daemon*>()> daemons;
    ~StopAll() {
      for (Daemon* d : daemons()) d->process->Stop(std::chrono::seconds(10));
    }
  } stop_all{all};

  // ---- the downstream daemons first: the retarget daemon factorises
  spdlog::info("live: starting the retarget daemon ({} vertices) and the tracker daemon",
               report.scan_vertices);
  retargeter.process->Start();
  tracker.process->Start();
  WaitUntilAnswering(context, tracker, o.startup_timeout_s, stop);
  WaitUntilAnswering(context, retargeter, o.startup_timeout_s, stop);
  if (const nlohmann::json status = ParsedOrNull(AskStatus(context, retargeter));
      status.is_object() && status.contains("startup_s")) {
    report.retarget_startup_s = status["startup_s"].get<double>();
  }

  // This run's own subscriptions: the poses (for the BVH and the error)
  // and the scans (the recording and the latency).
  zmq::socket_t poses = Subscriber(context, tracker_publish, "pose");
  zmq::socket_t scans = Subscriber(context, retarget_publish, "scan");
  retarget::ScanRecorder recorder({o.out / "scan", o.record_ply, /*pc2=*/true}, scan);

  // ---- the cameras: every acquire daemon paced from one epoch
  const std::int64_t epoch_ns = RealtimeNs() + static_cast<std::int64_t>(o.lead_s * 1e9);
  for (int k = 0; k < o.hosts; ++k) {
    const std::string name = "acquire-" + std::to_string(k);
    const fs::path file = config / (name + ".yaml");
    internal::WriteTextFile(file, internal::AcquireConfigText(hosts[static_cast<std::size_t>(k)],
                                                              o.session, info.cameras, epoch_ns));
    acquirers.push_back(MakeDaemon(o, net::DaemonKind::kAcquire, name, "acquire", file,
                                   hosts[static_cast<std::size_t>(k)].control_port));
    acquirers.back().process->Start();
  }
  spdlog::info("live: {} acquire daemons replay {} ({} cameras, {} frame sets at {} fps)", o.hosts,
               o.session.string(), num_cameras, report.frames, info.fps);

  // ---- the run
  const double period_s = 1.0 / info.fps;
  const std::int64_t end_due_ns = epoch_ns + (last_ns - first_ns);
  const std::int64_t last_frame = *frame_indices.rbegin();
  std::map<std::int64_t, tracking::PoseVector> tracked;  // by frame index
  std::vector<std::int64_t> scan_frames;                 // in arrival order
  std::vector<double> latencies_ms;
  std::int64_t first_scan_ns = 0, last_scan_ns = 0;
  bool crashed = false;
  std::int64_t killed_ns = 0;  // when the crash test's SIGKILL went
  auto last_resume_poll = Clock::now();
  auto last_progress = Clock::now();
  zmq::pollitem_t items[] = {{poses.handle(), 0, ZMQ_POLLIN, 0},
                             {scans.handle(), 0, ZMQ_POLLIN, 0}};
  net::WireMessage message;
  // Every pose waiting on this run's subscriber, into `tracked`.
  auto receive_poses = [&] {
    while (net::ReceiveMessage(poses, &message, zmq::recv_flags::dontwait)) {
      if (auto pose = net::DecodePose(net::View(message));
          pose && pose->parameters.size() == static_cast<std::size_t>(tracking::kNumDofs)) {
        tracked[pose->stamp.frame_index] =
            Eigen::Map<const tracking::PoseVector>(pose->parameters.data());
        if (crashed && report.resume_s < 0 && o.crash.daemon == "tracker")
          report.resume_s = static_cast<double>(RealtimeNs() - killed_ns) * 1e-9;
      }
    }
  };
  for (;;) {
    zmq::poll(items, 2, std::chrono::milliseconds(20));
    if (items[0].revents & ZMQ_POLLIN) receive_poses();
    if (items[1].revents & ZMQ_POLLIN) {
      while (net::ReceiveMessage(scans, &message, zmq::recv_flags::dontwait)) {
        const std::int64_t now_ns = RealtimeNs();
        auto frame = net::DecodeScan(net::View(message));
        if (!frame || frame->vertices.rows() != scan.V.rows()) continue;
        latencies_ms.push_back(static_cast<double>(now_ns - frame->stamp.host_timestamp_ns) * 1e-6);
        if (crashed && report.resume_s < 0 && o.crash.daemon == "retarget")
          report.resume_s = static_cast<double>(now_ns - killed_ns) * 1e-9;
        if (scan_frames.empty()) first_scan_ns = now_ns;
        last_scan_ns = now_ns;
        scan_frames.push_back(frame->stamp.frame_index);
        if (!recorder.Push(frame->stamp.frame_index, frame->vertices.cast<double>()))
          spdlog::warn("live: the recorder is behind; scan frame {} not recorded",
                       frame->stamp.frame_index);
      }
    }
    const std::int64_t now_ns = RealtimeNs();
    if (!o.crash.daemon.empty() && !crashed &&
        now_ns >= epoch_ns + static_cast<std::int64_t>(o.crash.at_s * 1e9)) {
      Daemon& victim = o.crash.daemon == "acquire"   ? acquirers.front()
                       : o.crash.daemon == "tracker" ? tracker
                                                     : retargeter;
      spdlog::warn("live: crash test: SIGKILL to the {} daemon, then started again",
                   victim.process->name());
      killed_ns = now_ns;
      victim.process->Signal(SIGKILL);
      while (victim.process->Running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
      victim.process->Start();
      ++report.restarts;
      crashed = true;
    }
    // The acquire daemon's frames go only to the tracker: its status says
    // when the restarted one publishes again (asked every 100 ms, briefly,
    // so that the scans' arrival times stay true).
    if (crashed && report.resume_s < 0 && o.crash.daemon == "acquire" &&
        Clock::now() - last_resume_poll > std::chrono::milliseconds(100)) {
      last_resume_poll = Clock::now();
      if (PublishedFrames(ParsedOrNull(
              AskStatus(context, acquirers.front(), std::chrono::milliseconds(30)))) > 0)
        report.resume_s = static_cast<double>(RealtimeNs() - killed_ns) * 1e-9;
    }
    for (Daemon* d : all()) {
      if (!d->process->Running() && d->process->exit_code().value_or(0) != 0)
        throw ExitedEarly(*d->process);
    }
    if (Clock::now() - last_progress > std::chrono::seconds(2) && !o.quiet) {
      last_progress = Clock::now();
      spdlog::info("live: {:.1f} s, {} poses, {} scans, latency median {:.0f} ms",
                   static_cast<double>(now_ns - epoch_ns) * 1e-9, tracked.size(),
                   scan_frames.size(), Percentile(latencies_ms, 0.5));
    }
    if (stopped()) break;
    // Done once the replay is over and the last frame's scan is in, or
    // nothing has come for drain_s after it (what is still missing was
    // dropped on the way; the tracker's first frame, a global search, may
    // take seconds on a loaded machine).
    const double after_end_s = static_cast<double>(now_ns - end_due_ns) * 1e-9;
    const bool last_in = !scan_frames.empty() && scan_frames.back() >= last_frame;
    const double quiet_s = static_cast<double>(now_ns - std::max(last_scan_ns, end_due_ns)) * 1e-9;
    if (after_end_s > period_s && (last_in || quiet_s > o.drain_s)) break;
    if (after_end_s > o.drain_s + 60.0) break;  // a chain that stalled entirely
  }

  // A pose can still be on its way to this run's subscriber when the scan
  // made from it has come, or when the run stopped at the last scan (two
  // sockets, two senders): the poses are drained a little longer, and any
  // still missing are named.
  const auto drain_until = Clock::now() + std::chrono::milliseconds(500);
  while (static_cast<std::int64_t>(tracked.size()) < report.frames && Clock::now() < drain_until) {
    zmq::poll(items, 1, std::chrono::milliseconds(20));
    receive_poses();
  }
  if (static_cast<std::int64_t>(tracked.size()) < report.frames) {
    std::string missing;
    int listed = 0;
    for (const std::int64_t index : frame_indices) {
      if (tracked.contains(index)) continue;
      if (listed++ < 10) missing += (missing.empty() ? "" : ", ") + std::to_string(index);
    }
    spdlog::warn("live: {} of {} frames' poses never reached this run (frames {}{})",
                 report.frames - static_cast<std::int64_t>(tracked.size()), report.frames, missing,
                 listed > 10 ? ", ..." : "");
  }

  // ---- the daemons' last figures, then stop them
  constexpr std::chrono::milliseconds kLastWait(5000);
  report.tracker_status = AskStatus(context, tracker, kLastWait);
  report.retarget_status = AskStatus(context, retargeter, kLastWait);
  for (const Daemon& a : acquirers)
    report.acquire_status.push_back(AskStatus(context, a, kLastWait));
  for (Daemon* d : all()) {
    const int code = d->process->Stop(std::chrono::seconds(10));
    if (code != 0) spdlog::warn("live: {} exited with code {}", d->process->name(), code);
  }
  poses.close();
  scans.close();
  recorder.Finish();
  if (const std::string error = recorder.TakeError(); !error.empty())
    spdlog::warn("live: recording: {}", error);

  report.scans = static_cast<std::int64_t>(scan_frames.size());
  report.dropped = std::max<std::int64_t>(0, report.frames - report.scans);
  report.in_order = std::adjacent_find(scan_frames.begin(), scan_frames.end(),
                                       [](std::int64_t a, std::int64_t b) { return b <= a; }) ==
                    scan_frames.end();
  report.tracked_frames = static_cast<std::int64_t>(tracked.size());
  if (report.scans > 1 && last_scan_ns > first_scan_ns) {
    report.fps = static_cast<double>(report.scans - 1) /
                 (static_cast<double>(last_scan_ns - first_scan_ns) * 1e-9);
  }
  if (report.scans > 0) report.wall_s = static_cast<double>(last_scan_ns - epoch_ns) * 1e-9;
  report.latency_median_ms = Percentile(latencies_ms, 0.5);
  report.latency_p95_ms = Percentile(latencies_ms, 0.95);
  report.latency_max_ms = Percentile(latencies_ms, 1.0);

  // ---- the tracked motion: BVH and its error against the ground truth
  tracking::TemplateBody body(shape.skeleton, shape.girths);
  if (!tracked.empty()) {
    tracking::MotionClip clip;
    clip.fps = info.fps;
    clip.shape = shape.skeleton;
    std::vector<tracking::FrameReport> frames;
    for (const auto& [index, pose] : tracked) {
      clip.poses.push_back(pose);
      tracking::FrameReport frame;
      frame.frame_index = index;
      frame.pose = pose;
      frames.push_back(frame);
    }
    tracking::WriteBvh(o.out / "tracked.bvh", tracking::TemplateMotionToBvh(clip));
    if (report.has_ground_truth) {
      const tracking::JointErrorSummary error =
          tracking::CompareJoints(session.ReadGroundTruthTable("joints"), body.skeleton(), frames);
      report.mpjpe_mm = error.mean_mm;
      report.worst_frame_mm = error.worst_frame_mm;
      report.has_ground_truth = error.frames > 0;
    }
  }

  // ---- the pictures, from what was recorded
  if (o.preview && !o.record_ply) report.preview_note = "no PLY frames recorded to draw";
  if (o.preview && o.record_ply && !scan_frames.empty()) {
    try {
      PreviewOptions preview_options;
      preview_options.camera = o.preview_camera;
      preview_options.video = o.out / "preview.mp4";
      preview_options.contact_sheet = o.out / "contact_sheet.png";
      preview_options.expected_frames = static_cast<std::int64_t>(scan_frames.size());
      PreviewWriter preview(session, body.zero_pose_mesh().F, scan.F, scan.V, preview_options);
      std::vector<std::int64_t> order = scan_frames;
      std::sort(order.begin(), order.end());
      order.erase(std::unique(order.begin(), order.end()), order.end());
      for (const std::int64_t index : order) {
        const auto pose = tracked.find(index);
        const fs::path ply = o.out / "scan" / retarget::ScanFrameFileName(index);
        if (pose == tracked.end() || !fs::exists(ply)) continue;
        preview.Add(index, body.Pose(pose->second), ReadMesh(ply).V);
      }
      report.preview_codec = preview.Finish().codec;
    } catch (const std::exception& e) {
      report.preview_note = e.what();
      spdlog::warn("live: no preview: {}", e.what());
    }
  }
  internal::WriteTextFile(o.out / "report.json", report.ToJson() + "\n");
  return report;
}

}  // namespace scanimate::live
