#pragma once
// How a command that writes a folder of results keeps a failed or killed run
// from leaving half an output (docs/formats.md "Staging"): it writes into a
// hidden staging folder `OUT/.scanimate-partial-PID` and moves the finished
// files into OUT at the end. A staging folder is removed when the run ends,
// and one left by a killed run (its PID gone) is removed by the next run.
//
//   CreatedFolder output(out);           // removed again if the run fails
//   RemoveAbandonedStaging(out);
//   StagingFolder staging(out);          // write into staging.path()
//   ... move the files into out ...; output.Keep();
#include <filesystem>
#include <string_view>

namespace scanimate {

inline constexpr std::string_view kStagingPrefix = ".scanimate-partial-";

// Removes the staging folders in `output_folder` of earlier runs whose process
// is gone (killed with SIGKILL, or the machine lost power).
void RemoveAbandonedStaging(const std::filesystem::path& output_folder);

// `output_folder/.scanimate-partial-PID`, created now, removed with its
// contents when this object goes.
class StagingFolder {
 public:
  explicit StagingFolder(const std::filesystem::path& output_folder);
  ~StagingFolder();
  StagingFolder(const StagingFolder&) = delete;
  StagingFolder& operator=(const StagingFolder&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// The output folder, created now when missing, and removed again when this
// run created it and it is still empty when this object goes without Keep():
// a failed run leaves nothing behind.
class CreatedFolder {
 public:
  explicit CreatedFolder(const std::filesystem::path& path);
  ~CreatedFolder();
  CreatedFolder(const CreatedFolder&) = delete;
  CreatedFolder& operator=(const CreatedFolder&) = delete;
  void Keep() { kept_ = true; }

 private:
  std::filesystem::path path_;
  bool created_;
  bool kept_ = false;
};

}  // namespace scanimate
