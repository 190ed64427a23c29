// The built-in camera backends' factories for the fuzz build, which has none
// of them: the config reader it fuzzes checks a camera URI's form only
// (ParseCameraUri) and never opens a camera, so these are never called.
#include <cstdio>
#include <cstdlib>

#include "backends.h"

namespace scanimate::acquisition::internal {
namespace {

[[noreturn]] void NotInTheFuzzBuild(const char* what) {
  std::fprintf(stderr, "%s: the fuzz build has no camera backends\n", what);
  std::abort();
}

}  // namespace

std::unique_ptr<CameraSource> OpenAravisCamera(const CameraUri&, int) {
  NotInTheFuzzBuild("aravis");
}
std::vector<std::string> DiscoverAravisCameras() { NotInTheFuzzBuild("aravis"); }
std::unique_ptr<CameraSource> OpenV4l2Camera(const CameraUri&, int) { NotInTheFuzzBuild("v4l2"); }
std::vector<std::string> DiscoverV4l2Cameras() { NotInTheFuzzBuild("v4l2"); }
std::unique_ptr<CameraSource> OpenLibcameraCamera(const CameraUri&, int) {
  NotInTheFuzzBuild("libcamera");
}
std::vector<std::string> DiscoverLibcameraCameras() { NotInTheFuzzBuild("libcamera"); }
std::unique_ptr<CameraSource> OpenReplayCamera(const CameraUri&, int) {
  NotInTheFuzzBuild("replay");
}

}  // namespace scanimate::acquisition::internal
