// sim:// (the live simulated studio, registered as a camera backend) and
// replay:// of a simulated session.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "scanimate/acquisition/camera.h"
#include "scanimate/core/session.h"
#include "scanimate/sim/people.h"
#include "scanimate/sim/renderer.h"
#include "scanimate/sim/sim_camera.h"
#include "scanimate/sim/studio.h"
#include "testing/input_error.h"
#include "testing/temp_folder.h"

namespace scanimate::sim {
namespace {

using namespace std::chrono_literals;
using acquisition::CameraFrame;
using acquisition::CameraState;
using acquisition::GrabResult;
using acquisition::OpenCamera;
using acquisition::SettingsResult;
using test_support::InputErrorOf;
using test_support::TempFolder;

// As the program does at start-up.
[[maybe_unused]] const bool registered = (RegisterSimCameraBackend(), true);

#define SKIP_WITHOUT_OPENGL()                                                 \
  do {                                                                        \
    std::string why;                                                          \
    if (!HeadlessOpenGlAvailable(&why)) GTEST_SKIP() << "no OpenGL: " << why; \
  } while (0)

constexpr char kRig[] = "cameras=2&frames=3&rate=fast&width=160&height=120";

TEST(SimCameraTest, TwoCamerasOfOneRigDeliverTheSameFramesDifferentViews) {
  SKIP_WITHOUT_OPENGL();
  const auto cam0 = OpenCamera(std::string("sim://?camera=0&") + kRig, 0);
  const auto cam1 = OpenCamera(std::string("sim://?camera=1&") + kRig, 1);
  EXPECT_EQ(cam0->Configure({}).status, SettingsResult::Status::kValid);
  EXPECT_EQ(cam0->applied().width, 160);
  cam0->Start();
  cam1->Start();
  std::vector<std::int64_t> indices0, indices1;
  CameraFrame frame0, frame1;
  while (cam0->Grab(&frame0, 10s) == GrabResult::kFrame) {
    ASSERT_EQ(cam1->Grab(&frame1, 10s), GrabResult::kFrame);
    EXPECT_EQ(frame0.camera, 0);
    EXPECT_EQ(frame1.camera, 1);
    ASSERT_EQ(frame0.image.size(), cv::Size(160, 120));
    ASSERT_EQ(frame0.image.type(), CV_8UC3);
    EXPECT_GT(cv::norm(frame0.image, frame1.image, cv::NORM_L1), 0) << "the same view twice";
    indices0.push_back(frame0.stamp.frame_index);
    indices1.push_back(frame1.stamp.frame_index);
  }
  EXPECT_EQ(indices0, (std::vector<std::int64_t>{0, 1, 2}));
  EXPECT_EQ(indices0, indices1);
  EXPECT_EQ(cam1->Grab(&frame1, 10ms), GrabResult::kEnded);
  EXPECT_EQ(cam0->state(), CameraState::kStopped);
  EXPECT_EQ(cam0->statistics().frames, 3);
}

TEST(SimCameraTest, BadQueriesSayWhat) {
  EXPECT_THAT(InputErrorOf([] { OpenCamera("sim://?camera=0&colour=red", 0); }),
              ::testing::HasSubstr("unknown query key 'colour'"));
  EXPECT_THAT(InputErrorOf([] { OpenCamera("sim://?rate=slow", 0); }),
              ::testing::HasSubstr("'rate' must be 'fps' or 'fast'"));
}

// A bad option is reported as what it is, not as a missing OpenGL.
TEST(SimCameraTest, BadOptionsKeepTheirMessage) {
  const std::string message = InputErrorOf([] { OpenCamera("sim://?camera=0&width=0", 0); });
  EXPECT_THAT(message, ::testing::HasSubstr("sim://?camera=0&width=0: "));
  EXPECT_THAT(message, ::testing::HasSubstr("width"));
  EXPECT_THAT(message, ::testing::Not(::testing::HasSubstr("OpenGL")));
  EXPECT_THAT(message, ::testing::Not(::testing::HasSubstr("no camera found")));
}

TEST(ReplaySimulatedSessionTest, ReplaysWhatTheSimulatorWrote) {
  SKIP_WITHOUT_OPENGL();
  TempFolder temp("replay_sim");
  PersonOptions person;
  person.target_triangles = 20000;
  const Person performer = GeneratePerson(person);
  WalkOptions walk;
  walk.duration_s = 2;
  walk.shape = performer.shape;
  SimulationOptions options;
  options.rig.num_cameras = 2;
  options.rig.width = 160;
  options.rig.height = 120;
  options.num_frames = 4;
  options.write_template = false;
  {
    StudioSimulation simulation(performer, GenerateWalk(walk), options);
    WriteSimulatedSession(simulation, temp / "session");
  }
  const SessionReader session(temp / "session");
  const auto camera =
      OpenCamera("replay://" + (temp / "session").string() + "?camera=cam1&rate=fast", 1);
  camera->Start();
  CameraFrame frame;
  std::size_t k = 0;
  while (camera->Grab(&frame, 1s) == GrabResult::kFrame) {
    ASSERT_LT(k, session.frames(1).size());
    EXPECT_EQ(frame.stamp, session.frames(1)[k]);
    EXPECT_EQ(cv::norm(frame.image, session.ReadFrame(1, k), cv::NORM_INF), 0);
    ++k;
  }
  EXPECT_EQ(k, session.frames(1).size());
  EXPECT_GT(k, 0u);
}

}  // namespace
}  // namespace scanimate::sim
