#include "scanimate/sim/studio.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "scanimate/core/error.h"
#include "scanimate/core/mesh_io.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/progress.h"
#include "scanimate/tracking/pose_tables.h"
#include "scanimate/tracking/template_body.h"

namespace scanimate::sim {
using tracking::BodyShape;
using tracking::Bone;
using tracking::DofInfo;
using tracking::DofKind;
using tracking::Dofs;
using tracking::JointName;
using tracking::kNumBones;
using tracking::kNumDofs;
using tracking::MotionClip;
using tracking::PoseVector;
using tracking::SegmentGirths;
using tracking::Skeleton;
using tracking::TemplateBody;
using tracking::WriteTemplateLabels;

namespace fs = std::filesystem;
namespace {

nlohmann::json ShapeJson(const BodyShape& s) {
  return {{"hip_half_width", s.hip_half_width},
          {"hip_drop", s.hip_drop},
          {"pelvis_length", s.pelvis_length},
          {"abdomen_length", s.abdomen_length},
          {"chest_length", s.chest_length},
          {"head_length", s.head_length},
          {"shoulder_half_width", s.shoulder_half_width},
          {"shoulder_height", s.shoulder_height},
          {"upper_arm_length", s.upper_arm_length},
          {"forearm_length", s.forearm_length},
          {"hand_length", s.hand_length},
          {"thigh_length", s.thigh_length},
          {"shank_length", s.shank_length},
          {"ankle_height", s.ankle_height},
          {"foot_length", s.foot_length},
          {"heel_length", s.heel_length}};
}

void WriteJson(const fs::path& path, const nlohmann::json& json) {
  const fs::path temporary = fs::path(path.string() + ".tmp");
  {
    std::ofstream out(temporary);
    out << json.dump(2) << "\n";
    if (!out) throw InputError(path.string() + ": cannot write");
  }
  fs::rename(temporary, path);
}

SessionInfo BaseSessionInfo(const RigOptions& rig, const StudioOptions& studio,
                            const Calibration& calibration) {
  SessionInfo info;
  info.rig = "simulated-" + std::to_string(rig.num_cameras) + "-camera-rig";
  info.fps = rig.fps;
  info.width = rig.width;
  info.height = rig.height;
  info.pixel_format = studio.bayer ? PixelFormat::kBayerBggr8 : PixelFormat::kBgr8;
  for (const Camera& camera : calibration.cameras) info.cameras.push_back(camera.name);
  info.synthetic = true;
  info.has_masks = false;
  return info;
}

const cv::Mat& DeliveredImage(const CameraImages& images, bool bayer) {
  return bayer ? images.bayer : images.colour;
}

}  // namespace

bool SimulationOptions::IsValid(std::string* why) const {
  if (!rig.IsValid(why) || !studio.IsValid(why) || !faults.IsValid(why)) return false;
  if (num_frames < 0) {
    if (why) *why = "simulation: num_frames must not be negative";
    return false;
  }
  return true;
}

struct StudioSimulation::Impl {
  SimulationOptions options;
  Calibration calibration;
  Person performer;
  Skeleton skeleton;
  MotionClip motion;
  double root_scale = 1.0;
  FaultModel faults;
  StudioRenderer renderer;
  std::vector<CameraImages> images;

  Impl(Person performer_in, const MotionClip& motion_in, const SimulationOptions& options_in)
      : options(options_in),
        calibration(MakeRig(options_in.rig)),
        performer(std::move(performer_in)),
        skeleton(performer.shape),
        motion(std::abs(motion_in.fps - options_in.rig.fps) > 1e-9
                   ? Resample(motion_in, options_in.rig.fps)
                   : motion_in),
        root_scale(performer.shape.PelvisHeight() / motion.shape.PelvisHeight()),
        faults(options_in.faults, options_in.rig.num_cameras, options_in.rig.fps),
        renderer(calibration, options_in.studio) {
    if (motion.poses.empty()) throw std::invalid_argument("simulation: the motion has no frames");
    renderer.SetPerformer(performer.rest_mesh.F, performer.rest_mesh.V);
  }
};

StudioSimulation::StudioSimulation(Person performer, const MotionClip& motion,
                                   const SimulationOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  impl_ = std::make_unique<Impl>(std::move(performer), motion, options);
}

StudioSimulation::~StudioSimulation() = default;
StudioSimulation::StudioSimulation(StudioSimulation&&) noexcept = default;
StudioSimulation& StudioSimulation::operator=(StudioSimulation&&) noexcept = default;

const SimulationOptions& StudioSimulation::options() const { return impl_->options; }
const Calibration& StudioSimulation::calibration() const { return impl_->calibration; }
const Person& StudioSimulation::performer() const { return impl_->performer; }
const Skeleton& StudioSimulation::skeleton() const { return impl_->skeleton; }
double StudioSimulation::fps() const { return impl_->options.rig.fps; }
std::string StudioSimulation::RendererDescription() const {
  return impl_->renderer.DeviceDescription();
}

std::int64_t StudioSimulation::num_frames() const {
  return impl_->options.num_frames > 0 ? impl_->options.num_frames
                                       : static_cast<std::int64_t>(impl_->motion.poses.size());
}

PoseVector StudioSimulation::PoseAt(std::int64_t frame) const {
  const auto& poses = impl_->motion.poses;
  PoseVector pose =
      poses[std::clamp<std::int64_t>(frame, 0, static_cast<std::int64_t>(poses.size()) - 1)];
  // The motion's root path belongs to its own skeleton: scale it to the
  // performer's so strides match leg length and the feet stay on the floor.
  for (int d = 0; d < kNumDofs; ++d) {
    if (Dofs()[d].kind == DofKind::kTranslation) pose[d] *= impl_->root_scale;
  }
  return pose;
}

SessionInfo StudioSimulation::MakeSessionInfo() const {
  SessionInfo info = BaseSessionInfo(impl_->options.rig, impl_->options.studio, impl_->calibration);
  info.notes["performer"] = impl_->performer.name;
  info.notes["performer_height_m"] = std::to_string(impl_->performer.shape.Height());
  info.notes["renderer"] = RendererDescription();
  const FaultOptions& f = impl_->options.faults;
  info.notes["faults_seed"] = std::to_string(f.seed);
  info.notes["timestamp_jitter_s"] = std::to_string(f.timestamp_jitter_s);
  for (std::size_t c = 0; c < f.cameras.size() && c < info.cameras.size(); ++c) {
    const CameraFaults& cf = f.cameras[c];
    info.notes["faults_" + info.cameras[c]] =
        "drop " + std::to_string(cf.drop_probability) + ", offset_s " +
        std::to_string(cf.clock_offset_s) + ", drift_ppm " + std::to_string(cf.clock_drift_ppm) +
        ", dark " + std::to_string(cf.dark_from_frame) + ".." +
        std::to_string(cf.dark_until_frame) + ", disconnect " +
        std::to_string(cf.disconnect_from_frame) + ".." + std::to_string(cf.reconnect_at_frame);
  }
  if (f.lighting_change_frame >= 0) {
    info.notes["lighting_change"] = "frame " + std::to_string(f.lighting_change_frame) + ", gain " +
                                    std::to_string(f.lighting_change_gain);
  }
  if (f.flicker_amplitude > 0)
    info.notes["flicker_amplitude"] = std::to_string(f.flicker_amplitude);
  return info;
}

void StudioSimulation::RenderFrameSet(std::int64_t frame, SimulatedFrameSet* out) {
  Impl& impl = *impl_;
  const int num_cameras = static_cast<int>(impl.calibration.cameras.size());
  out->frame_index = frame;
  out->pose = PoseAt(frame);
  out->cameras.resize(num_cameras);
  bool any_delivered = false;
  bool one_gain = true;
  for (int c = 0; c < num_cameras; ++c) {
    out->cameras[c].fate = impl.faults.Fate(c, frame);
    any_delivered = any_delivered || out->cameras[c].fate.delivered;
    one_gain = one_gain && out->cameras[c].fate.light_gain == out->cameras[0].fate.light_gain;
  }
  if (!any_delivered) {
    for (SimulatedCameraFrame& camera : out->cameras)
      camera.image.release(), camera.silhouette.release();
    return;
  }
  FrameConditions conditions;
  conditions.light_gain = one_gain ? out->cameras[0].fate.light_gain : 1.0;
  conditions.noise_seed = impl.options.noise_seed + static_cast<std::uint32_t>(frame);
  impl.renderer.Render(PosePerson(impl.performer, out->pose), conditions, &impl.images);
  const bool bayer = impl.options.studio.bayer;
  for (int c = 0; c < num_cameras; ++c) {
    SimulatedCameraFrame& camera = out->cameras[c];
    if (!camera.fate.delivered) {
      camera.image.release();
      camera.silhouette.release();
      continue;
    }
    const cv::Mat& rendered = DeliveredImage(impl.images[c], bayer);
    if (camera.fate.dark) {
      camera.image = cv::Mat::zeros(rendered.size(), rendered.type());
    } else if (!one_gain) {
      // Per-camera exposure flicker: scale what was rendered at gain 1.
      rendered.convertTo(camera.image, -1, camera.fate.light_gain);
    } else {
      rendered.copyTo(camera.image);
    }
    impl.images[c].silhouette.copyTo(camera.silhouette);
  }
}

std::vector<cv::Mat> StudioSimulation::RenderBackgrounds() {
  impl_->renderer.RenderBackground(FrameConditions{1.0, impl_->options.noise_seed ^ 0x5eedu},
                                   &impl_->images);
  std::vector<cv::Mat> plates;
  for (const CameraImages& images : impl_->images)
    plates.push_back(DeliveredImage(images, impl_->options.studio.bayer).clone());
  return plates;
}

SimulationSummary WriteSimulatedSession(StudioSimulation& simulation, const fs::path& folder,
                                        Progress* progress) {
  const auto start = std::chrono::steady_clock::now();
  SessionWriter writer(folder, simulation.MakeSessionInfo());
  WriteCalibration(folder / "calibration.yaml", simulation.calibration());
  const std::vector<cv::Mat> plates = simulation.RenderBackgrounds();
  for (std::size_t c = 0; c < plates.size(); ++c)
    writer.WriteBackground(static_cast<int>(c), plates[c]);

  // Ground truth: who, in which pose, as which template.
  const Person& performer = simulation.performer();
  const Skeleton& skeleton = simulation.skeleton();
  WriteJson(writer.GroundTruthPath("performer.json"),
            {{"name", performer.name},
             {"height_m", performer.shape.Height()},
             {"shape", ShapeJson(performer.shape)},
             {"rest_pose", std::vector<double>(performer.rest_pose.data(),
                                               performer.rest_pose.data() + kNumDofs)}});
  WriteMesh(writer.GroundTruthPath("performer_rest.ply"), performer.rest_mesh,
            MeshFormat::kPlyBinary);
  const TemplateBody template_body(
      performer.shape,
      SegmentGirths().ScaledGirths(performer.shape.Height() / BodyShape().Height()));
  std::optional<Pc2Writer> template_poses;
  std::optional<Pc2Writer> performer_poses;
  if (simulation.options().write_template) {
    WriteMesh(writer.GroundTruthPath("template_reference.obj"),
              template_body.ReferenceMesh(performer.rest_pose), MeshFormat::kObj);
    WriteTemplateLabels(writer.GroundTruthPath("template_labels.json"), template_body);
    template_poses.emplace(writer.GroundTruthPath("template_poses.pc2"),
                           template_body.num_vertices(), 0.0f,
                           static_cast<float>(simulation.fps()));
  }
  if (simulation.options().write_performer_meshes) {
    performer_poses.emplace(writer.GroundTruthPath("performer_poses.pc2"),
                            static_cast<int>(performer.rest_mesh.V.rows()), 0.0f,
                            static_cast<float>(simulation.fps()));
  }
  writer.StartGroundTruthTable("poses", tracking::PoseTableColumns());
  writer.StartGroundTruthTable("joints", tracking::JointTableColumns());

  SimulationSummary summary;
  summary.renderer = simulation.RendererDescription();
  // Frame set k is written (coded, appended) on a second thread while k+1
  // renders: the session is written at about the renderer's rate.
  auto write_set = [&](std::int64_t k, const SimulatedFrameSet& set) {
    for (int c = 0; c < static_cast<int>(set.cameras.size()); ++c) {
      const SimulatedCameraFrame& camera = set.cameras[c];
      if (!camera.fate.delivered) {
        ++summary.lost_frames;
        continue;
      }
      writer.WriteFrame(c, camera.fate.stamp, camera.image);
      writer.WriteGroundTruthMask(c, k, camera.silhouette);
      ++summary.camera_frames;
    }
    writer.AppendGroundTruthRow("poses", tracking::PoseTableRow(k, set.pose));
    writer.AppendGroundTruthRow("joints", tracking::JointTableRow(k, skeleton, set.pose));
    if (template_poses) template_poses->Append(template_body.Pose(set.pose));
    if (performer_poses) performer_poses->Append(PosePerson(performer, set.pose));
    ++summary.frame_sets;
  };
  SimulatedFrameSet sets[2];
  std::future<void> writing;
  const std::int64_t frames = simulation.num_frames();
  for (std::int64_t k = 0; k < frames; ++k) {
    SimulatedFrameSet& set = sets[k % 2];
    const auto render_start = std::chrono::steady_clock::now();
    simulation.RenderFrameSet(k, &set);
    summary.render_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - render_start).count();
    if (writing.valid()) writing.get();  // rethrows the writer's error (disk full)
    writing = std::async(std::launch::async, write_set, k, std::cref(set));
    if (progress) progress->Advance();
  }
  if (writing.valid()) writing.get();
  if (template_poses) template_poses->Finish();
  if (performer_poses) performer_poses->Finish();
  writer.Finish();
  summary.bytes = writer.bytes_written();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

// ------------------------------------------------------ calibration footage --

CharucoBoardOptions LargeCharucoBoard() {
  CharucoBoardOptions board;
  board.squares_x = 5;
  board.squares_y = 7;
  board.square_length_m = 0.15;
  board.marker_length_m = 0.11;
  board.margin_m = 0.03;
  return board;
}

CheckerboardOptions LargeCheckerboard() {
  CheckerboardOptions board;
  board.squares_x = 7;
  board.squares_y = 10;
  board.square_length_m = 0.11;
  board.margin_m = 0.08;
  return board;
}

bool CalibrationFootageOptions::IsValid(std::string* why) const {
  if (!rig.IsValid(why) || !studio.IsValid(why)) return false;
  if (board == CalibrationBoardKind::kCharuco ? !charuco.IsValid(why) : !checkerboard.IsValid(why))
    return false;
  if (num_frames <= 0) {
    if (why) *why = "calibration footage: num_frames must be positive";
    return false;
  }
  if (close_ups_per_camera < 0 || close_ups_per_camera > 100) {
    if (why) *why = "calibration footage: close_ups_per_camera must be in [0, 100]";
    return false;
  }
  return true;
}

namespace {

constexpr double kBoardThicknessM = 0.005;

// The board's path: it drifts through the volume at chest height while it
// turns all the way round (so every camera sees its face) and tilts.
Eigen::Isometry3d BoardPose(std::int64_t frame, std::int64_t frames, std::uint32_t seed,
                            double width, double height) {
  const double u =
      static_cast<double>(frame) / static_cast<double>(std::max<std::int64_t>(frames - 1, 1));
  const double phase = 0.7 * seed;
  const double pi = std::numbers::pi;
  const Eigen::Vector3d centre(0.6 * std::sin(2 * pi * u * 1.5 + phase),
                               1.25 + 0.45 * std::sin(2 * pi * u * 2.3 + phase),
                               0.6 * std::cos(2 * pi * u * 1.1 + phase));
  // Board frame: z into the board, the printed face towards -z. Face the
  // printed side outwards at azimuth `yaw`, tilted about the board's x.
  const double yaw = 2 * pi * u + phase;
  const double tilt = 0.45 * std::sin(2 * pi * u * 3.0);
  const double roll = 0.35 * std::sin(2 * pi * u * 2.0 + 1.0);
  const Eigen::Vector3d outward(std::sin(yaw), 0, std::cos(yaw));
  // z_board = -outward (so the face, seen from -z, looks outward); y_board down.
  Eigen::Matrix3d R;
  const Eigen::Vector3d z = -outward;
  const Eigen::Vector3d y = -Eigen::Vector3d::UnitY();
  R.col(0) = y.cross(z).normalized();
  R.col(1) = y;
  R.col(2) = z;
  const Eigen::Matrix3d tilted =
      R * Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitX()).toRotationMatrix() *
      Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Isometry3d world_from_board = Eigen::Isometry3d::Identity();
  world_from_board.linear() = tilted;
  // The board origin is its top-left corner: place its middle on the path.
  world_from_board.translation() = centre - tilted * Eigen::Vector3d(width / 2, height / 2, 0);
  return world_from_board;
}

// The board held up to `camera`, the k-th of its close-ups: its middle on a
// 3x3 grid over the image (out to the corners), 2.3 or 2.9 m away, turned
// landscape and tilted up to about 30 degrees, as a person covers a camera's
// image when calibrating its intrinsics. It is brought nearer while it would
// reach into the floor, and its grid point pulled towards the image's middle
// until the whole printed board is in the image.
Eigen::Isometry3d CloseUpPose(const Camera& camera, int width, int height, int k, double board_w,
                              double board_h) {
  const double pi = std::numbers::pi;
  const double grid[3] = {0.12, 0.5, 0.88};
  const double tilt_x = 0.75 * std::sin(1.7 * k + 0.3);
  const double tilt_y = 0.75 * std::cos(2.3 * k + 0.9);
  const double roll = pi / 2 + 0.2 * std::sin(3.1 * k);  // landscape, as the image is
  const Eigen::Matrix3d world_from_cam = camera.rotation_cam_from_world.transpose();
  const CameraIntrinsics& in = camera.intrinsics;
  double distance = k % 2 == 0 ? 2.9 : 2.3;
  double pull = 1.0;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  for (int attempt = 0; attempt < 60; ++attempt) {
    const double u = 0.5 + pull * (grid[k % 3] - 0.5);
    const double v = 0.5 + pull * (grid[(k / 3) % 3] - 0.5);
    const Eigen::Vector3d ray =
        (world_from_cam *
         Eigen::Vector3d((u * (width - 1) - in.cx) / in.fx, (v * (height - 1) - in.cy) / in.fy, 1))
            .normalized();
    // Board frame: z away from the camera (the printed face towards it), y down.
    Eigen::Matrix3d facing;
    Eigen::Vector3d y = -Eigen::Vector3d::UnitY();
    y = (y - y.dot(ray) * ray).normalized();
    facing.col(0) = y.cross(ray);
    facing.col(1) = y;
    facing.col(2) = ray;
    const Eigen::Matrix3d turned =
        facing * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
        Eigen::AngleAxisd(tilt_x, Eigen::Vector3d::UnitX()).toRotationMatrix() *
        Eigen::AngleAxisd(tilt_y, Eigen::Vector3d::UnitY()).toRotationMatrix();
    pose.linear() = turned;
    pose.translation() = camera.CentreInWorld() + distance * ray -
                         turned * Eigen::Vector3d(board_w / 2, board_h / 2, 0);
    bool above_floor = true, in_image = true;
    for (const Eigen::Vector3d& corner :
         {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(board_w, 0, 0), Eigen::Vector3d(0, board_h, 0),
          Eigen::Vector3d(board_w, board_h, 0)}) {
      const Eigen::Vector3d world = pose * corner;
      Eigen::Vector2d pixel;
      above_floor = above_floor && world.y() > 0.05;
      in_image = in_image && camera.Project(world, &pixel) && pixel.x() > 8 && pixel.y() > 8 &&
                 pixel.x() < width - 9 && pixel.y() < height - 9;
    }
    if (!above_floor && distance > 1.2) {
      distance *= 0.92;
    } else if (!in_image && pull > 0.02) {
      pull *= 0.85;
    } else {
      break;
    }
  }
  return pose;
}

}  // namespace

SimulationSummary WriteCalibrationSession(const CalibrationFootageOptions& options,
                                          const fs::path& folder, Progress* progress) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument(why);
  const auto start = std::chrono::steady_clock::now();
  const Calibration calibration = MakeRig(options.rig);
  StudioRenderer renderer(calibration, options.studio);
  const bool charuco = options.board == CalibrationBoardKind::kCharuco;
  const BoardProp board =
      charuco ? MakeCharucoBoard(options.charuco) : MakeCheckerboard(options.checkerboard);
  const int prop = renderer.AddProp(board.mesh, board.uv, board.texture_bgr);
  // The renderer draws props from both sides; a real board is printed on one
  // and backed by plain board. The backing sits just behind the print, so
  // it hides the print from behind and is hidden by it from the front.
  Mesh backing_mesh = board.mesh;
  backing_mesh.V.col(2).array() += kBoardThicknessM;
  const int backing =
      renderer.AddProp(backing_mesh, board.uv, cv::Mat(8, 8, CV_8UC3, cv::Scalar(150, 155, 160)));

  SessionInfo info = BaseSessionInfo(options.rig, options.studio, calibration);
  info.notes["content"] = charuco ? "charuco calibration board" : "checkerboard calibration board";
  SessionWriter writer(folder, info);
  WriteCalibration(writer.GroundTruthPath("calibration.yaml"), calibration);
  nlohmann::json board_json = {{"kind", charuco ? "charuco" : "checkerboard"},
                               {"width_m", board.width_m},
                               {"height_m", board.height_m}};
  if (charuco) {
    board_json["squares_x"] = options.charuco.squares_x;
    board_json["squares_y"] = options.charuco.squares_y;
    board_json["square_length_m"] = options.charuco.square_length_m;
    board_json["marker_length_m"] = options.charuco.marker_length_m;
    board_json["dictionary"] = options.charuco.dictionary;
    board_json["margin_m"] = options.charuco.margin_m;
  } else {
    board_json["squares_x"] = options.checkerboard.squares_x;
    board_json["squares_y"] = options.checkerboard.squares_y;
    board_json["square_length_m"] = options.checkerboard.square_length_m;
    board_json["margin_m"] = options.checkerboard.margin_m;
  }
  nlohmann::json corners = nlohmann::json::array();
  for (const Eigen::Vector3d& corner : board.corners)
    corners.push_back({corner.x(), corner.y(), corner.z()});
  board_json["corners_in_board_frame"] = corners;
  WriteJson(writer.GroundTruthPath("board.json"), board_json);

  std::vector<std::string> columns = {"frame_index"};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) columns.push_back("r" + std::to_string(i) + std::to_string(j));
  }
  for (const char* t : {"tx", "ty", "tz"}) columns.emplace_back(t);
  writer.StartGroundTruthTable("board_poses", columns);

  std::vector<CameraImages> plates;
  renderer.RenderBackground(FrameConditions{}, &plates);
  for (std::size_t c = 0; c < plates.size(); ++c) {
    writer.WriteBackground(static_cast<int>(c), DeliveredImage(plates[c], options.studio.bayer));
  }
  SimulationSummary summary;
  summary.renderer = renderer.DeviceDescription();
  std::vector<CameraImages> images;
  const Vertices no_performer(0, 3);
  const double frame_period_ns = 1e9 / options.rig.fps;
  for (std::int64_t k = 0; k < options.frame_sets(); ++k) {
    const std::int64_t close_up = k - options.num_frames;
    const Eigen::Isometry3d world_from_board =
        close_up < 0 ? BoardPose(k, options.num_frames, options.seed, board.width_m, board.height_m)
                     : CloseUpPose(calibration.cameras[close_up / options.close_ups_per_camera],
                                   options.rig.width, options.rig.height,
                                   static_cast<int>(close_up % options.close_ups_per_camera),
                                   board.width_m, board.height_m);
    renderer.SetPropPose(prop, world_from_board, true);
    renderer.SetPropPose(backing, world_from_board, true);
    renderer.Render(no_performer,
                    FrameConditions{1.0, options.seed + static_cast<std::uint32_t>(k)}, &images);
    const std::int64_t t = std::llround(k * frame_period_ns);
    for (std::size_t c = 0; c < images.size(); ++c) {
      writer.WriteFrame(static_cast<int>(c), FrameStamp{k, t, t},
                        DeliveredImage(images[c], options.studio.bayer));
      ++summary.camera_frames;
    }
    std::vector<double> row = {static_cast<double>(k)};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) row.push_back(world_from_board.linear()(i, j));
    }
    for (int i = 0; i < 3; ++i) row.push_back(world_from_board.translation()[i]);
    writer.AppendGroundTruthRow("board_poses", row);
    ++summary.frame_sets;
    if (progress) progress->Advance();
  }
  writer.Finish();
  summary.bytes = writer.bytes_written();
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace scanimate::sim
