#include "scanimate/retarget/scan_recorder.h"

#include <cstdio>
#include <utility>

#include "scanimate/core/mesh_io.h"

namespace scanimate::retarget {
namespace fs = std::filesystem;

std::string ScanFrameFileName(std::int64_t frame_index) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06lld.ply", static_cast<long long>(frame_index));
  return name;
}

ScanRecorder::ScanRecorder(const ScanRecording& recording, const Mesh& scan)
    : folder_(recording.folder), ply_(recording.ply), scan_faces_(scan.F) {
  created_.emplace(folder_);
  RemoveAbandonedStaging(folder_);
  staging_.emplace(folder_);
  if (recording.pc2) {
    WriteMesh(staging_->path() / "rest.obj", scan, MeshFormat::kObj);
    fs::rename(staging_->path() / "rest.obj", folder_ / "rest.obj");
    pc2_.emplace(staging_->path() / "animation.pc2", static_cast<int>(scan.V.rows()));
  }
  created_->Keep();
  thread_ = std::thread([this] { Loop(); });
}

ScanRecorder::~ScanRecorder() { Finish(); }

bool ScanRecorder::Push(std::int64_t frame_index, const Vertices& vertices) {
  std::lock_guard lock(mutex_);
  if (queue_.size() >= kQueueFrames) return false;
  queue_.push_back({frame_index, vertices});
  wake_.notify_one();
  return true;
}

void ScanRecorder::Finish() {
  {
    std::lock_guard lock(mutex_);
    if (done_) return;
    done_ = true;
    wake_.notify_one();
  }
  thread_.join();
  if (pc2_) {
    if (pc2_frames_ > 0) {
      pc2_->Finish();
      fs::rename(staging_->path() / "animation.pc2", folder_ / "animation.pc2");
    }
    pc2_.reset();
  }
  staging_.reset();
}

std::int64_t ScanRecorder::written() const {
  std::lock_guard lock(mutex_);
  return written_;
}

std::string ScanRecorder::TakeError() {
  std::lock_guard lock(mutex_);
  return std::exchange(error_, {});
}

void ScanRecorder::Loop() {
  Mesh mesh{Vertices(), scan_faces_};
  for (;;) {
    Frame frame;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return done_ || !queue_.empty(); });
      if (queue_.empty()) return;  // done and drained
      frame = std::move(queue_.front());
      queue_.pop_front();
    }
    try {
      if (pc2_) {
        pc2_->Append(frame.vertices);
        ++pc2_frames_;
      }
      if (ply_) {
        const std::string name = ScanFrameFileName(frame.index);
        mesh.V = std::move(frame.vertices);
        WriteMesh(staging_->path() / name, mesh, MeshFormat::kPlyBinary);
        fs::rename(staging_->path() / name, folder_ / name);
      }
      std::lock_guard lock(mutex_);
      ++written_;
    } catch (const std::exception& e) {
      std::lock_guard lock(mutex_);
      error_ = "recording frame " + std::to_string(frame.index) + ": " + e.what();
    }
  }
}

}  // namespace scanimate::retarget
