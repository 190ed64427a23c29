#pragma once
// Records deformed scan frames as they come (the retarget daemon's `record`,
// `scanimate live`'s recorder of the scan stream): NNNNNN.ply per frame,
// named by the source frame index, and/or animation.pc2 beside rest.obj.
// Frames are written on the recorder's own thread, so a slow disk never
// delays the caller; no file under its final name is ever half-written (a
// PLY is staged then renamed, the PC2 is moved into place by Finish).
//
//   ScanRecorder recorder({folder, /*ply=*/true, /*pc2=*/true}, scan);
//   recorder.Push(frame_index, deformed_vertices);
//   recorder.Finish();
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "scanimate/core/mesh.h"
#include "scanimate/core/pc2.h"
#include "scanimate/core/staging_folder.h"

namespace scanimate::retarget {

struct ScanRecording {
  std::filesystem::path folder;  // created (its parent must exist)
  bool ply = true;               // NNNNNN.ply per frame (binary, the scan's triangles)
  bool pc2 = false;              // animation.pc2 + rest.obj
};

// "000042.ply": the file of frame 42.
std::string ScanFrameFileName(std::int64_t frame_index);

class ScanRecorder {
 public:
  // Frames waiting to be written before Push refuses new ones.
  static constexpr std::size_t kQueueFrames = 50;

  // Creates the folder (and rest.obj for the PC2). Throws InputError or
  // std::filesystem::filesystem_error naming the folder when it cannot.
  ScanRecorder(const ScanRecording& recording, const Mesh& scan);
  ~ScanRecorder();  // Finish
  ScanRecorder(const ScanRecorder&) = delete;
  ScanRecorder& operator=(const ScanRecorder&) = delete;

  // Queues a frame (the scan's vertex count). False when the queue is full:
  // the frame is not recorded.
  bool Push(std::int64_t frame_index, const Vertices& vertices);
  // Writes what is queued, completes the PC2 and moves it into place.
  void Finish();

  std::int64_t written() const;
  // The last write's failure ("recording frame N: why"), cleared; "" if none.
  std::string TakeError();

 private:
  struct Frame {
    std::int64_t index;
    Vertices vertices;
  };
  void Loop();

  std::filesystem::path folder_;
  bool ply_;
  Triangles scan_faces_;
  std::optional<CreatedFolder> created_;
  std::optional<StagingFolder> staging_;
  std::optional<Pc2Writer> pc2_;  // written by the thread only, until it is joined
  std::int64_t pc2_frames_ = 0;

  mutable std::mutex mutex_;  // guards the members below
  std::condition_variable wake_;
  std::deque<Frame> queue_;
  bool done_ = false;
  std::int64_t written_ = 0;
  std::string error_;
  std::thread thread_;  // last: started once the rest is built
};

}  // namespace scanimate::retarget
