#pragma once
// The simulated studio: a performer (sim/people.h) moving (sim/motion.h) in
// front of the virtual rig (sim/rig.h), rendered (sim/renderer.h) with the
// studio's faults (sim/faults.h). It produces frame sets one at a time, so
// the same generator feeds the session writer below and a live camera
// source; WriteSimulatedSession records it in the session format of
// core/session.h with its ground truth.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "scanimate/core/camera.h"
#include "scanimate/core/session.h"
#include "scanimate/sim/calibration_board.h"
#include "scanimate/sim/faults.h"
#include "scanimate/sim/motion.h"
#include "scanimate/sim/people.h"
#include "scanimate/sim/renderer.h"
#include "scanimate/sim/rig.h"
#include "scanimate/tracking/skeleton.h"

namespace scanimate {
class Progress;
}

namespace scanimate::sim {

struct SimulationOptions {
  RigOptions rig;                       // cameras, image size, frame rate
  StudioOptions studio;                 // look, noise, shadows, Bayer output
  FaultOptions faults;                  // drops, clocks, dark cameras, lighting
  std::int64_t num_frames = 0;          // 0: as long as the motion
  std::uint32_t noise_seed = 1;         // sensor noise: frame k, camera set uses noise_seed + k
  bool write_template = true;           // ground truth: the posed template per frame (PC2)
  bool write_performer_meshes = false;  // ground truth: the posed performer per frame (PC2, large)
  bool IsValid(std::string* why) const;
};

struct SimulatedCameraFrame {
  CameraFrameFate fate;  // delivered? dark? timestamps, light gain
  cv::Mat image;       // the delivered frame in the session's pixel format; empty if not delivered
  cv::Mat silhouette;  // ground truth of that frame (CV_8UC1 0/255); empty if not delivered
};

struct SimulatedFrameSet {
  std::int64_t frame_index = 0;
  tracking::PoseVector pose;                  // the performer's skeleton pose
  std::vector<SimulatedCameraFrame> cameras;  // one per camera of the rig
};

class StudioSimulation {
 public:
  // `motion` is resampled to the rig's frame rate and its root motion scaled
  // to the performer's size. Throws std::invalid_argument on invalid options,
  // std::runtime_error when no OpenGL renderer can be created.
  StudioSimulation(Person performer, const tracking::MotionClip& motion,
                   const SimulationOptions& options);
  ~StudioSimulation();
  StudioSimulation(StudioSimulation&&) noexcept;
  StudioSimulation& operator=(StudioSimulation&&) noexcept;

  const SimulationOptions& options() const;
  const Calibration& calibration() const;
  const Person& performer() const;
  const tracking::Skeleton& skeleton() const;  // the performer's
  std::int64_t num_frames() const;
  double fps() const;
  // The performer's pose at a rig frame (clamped to the motion's end).
  tracking::PoseVector PoseAt(std::int64_t frame) const;
  // The session description of what this simulation writes.
  SessionInfo MakeSessionInfo() const;
  std::string RendererDescription() const;

  // Every camera's frame of rig frame `frame`, faults applied.
  void RenderFrameSet(std::int64_t frame, SimulatedFrameSet* out);
  // The empty studio per camera, in the session's pixel format.
  std::vector<cv::Mat> RenderBackgrounds();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct SimulationSummary {
  std::int64_t frame_sets = 0;     // rig frames simulated
  std::int64_t camera_frames = 0;  // frames written, all cameras
  std::int64_t lost_frames = 0;    // dropped or disconnected
  std::uint64_t bytes = 0;         // written
  double seconds = 0;              // wall time
  double render_seconds = 0;       // of which rendering the frame sets (the rest overlaps it)
  std::string renderer;            // the OpenGL device
};

// Writes a synthetic session into `folder` (which must not exist or be
// empty): session.yaml, calibration.yaml, every camera's frames and
// timestamps, background plates, and groundtruth/ (masks, poses.csv,
// joints.csv, performer.json, performer_rest.ply, the template's reference
// mesh, labels and posed meshes). docs/sessions.md describes the files.
SimulationSummary WriteSimulatedSession(StudioSimulation& simulation,
                                        const std::filesystem::path& folder,
                                        Progress* progress = nullptr);

enum class CalibrationBoardKind { kCharuco, kCheckerboard };

// 5 x 7 squares of 15 cm with 11 cm markers; 7 x 10 squares of 11 cm.
CharucoBoardOptions LargeCharucoBoard();
CheckerboardOptions LargeCheckerboard();

struct CalibrationFootageOptions {
  RigOptions rig;
  StudioOptions studio;
  CalibrationBoardKind board = CalibrationBoardKind::kCharuco;
  // Boards big enough for the rig to resolve their squares and markers from
  // across the volume (an A0-size print).
  CharucoBoardOptions charuco = LargeCharucoBoard();
  CheckerboardOptions checkerboard = LargeCheckerboard();
  std::int64_t num_frames = 120;  // the board's path through the volume
  // Then the board held up to each camera in turn, as one calibrates
  // intrinsics: this many frames per camera, spread over its image out to the
  // corners and tilted (frames num_frames onwards, camera by camera).
  int close_ups_per_camera = 9;
  std::uint32_t seed = 1;  // board path
  bool IsValid(std::string* why) const;
  std::int64_t frame_sets() const {  // the volume's and the close-ups'
    return num_frames + static_cast<std::int64_t>(close_ups_per_camera) * rig.num_cameras;
  }
};

// Calibration footage: the board moved and turned through the capture volume
// with no performer, every camera recording, then shown to each camera close
// up (CalibrationFootageOptions::close_ups_per_camera). The true calibration is kept
// aside in groundtruth/calibration.yaml (no calibration.yaml at the top: that
// is for the calibration tool to write), with the board (groundtruth/board.json)
// and its pose per frame (groundtruth/board_poses.csv).
SimulationSummary WriteCalibrationSession(const CalibrationFootageOptions& options,
                                          const std::filesystem::path& folder,
                                          Progress* progress = nullptr);

}  // namespace scanimate::sim
