#pragma once
// The virtual capture rig: cameras evenly spaced on a circle around the
// capture volume, all looking at its centre (world conventions in
// docs/conventions.md: metres, y up, floor y = 0, performer at the origin
// facing +z).
#include <string>

#include "scanimate/core/camera.h"

namespace scanimate::sim {

struct RigOptions {
  int num_cameras = 8;                // 1..64
  double radius_m = 3.5;              // horizontal distance of each camera from the y axis
  double camera_height_m = 2.0;       // height of every optical centre above the floor
  double look_at_height_m = 1.0;      // every camera looks at (0, look_at_height_m, 0)
  double first_camera_angle_deg = 0;  // cam0 at azimuth 0 = on the +z axis (in front of
                                      // the performer); cam i at +i*360/num_cameras,
                                      // counter-clockwise seen from above
  int width = 640;                    // image size in pixels, up to 1920 x 1200
  int height = 480;                   //
  double fps = 25;                    // frame rate (for session writers; not in the calibration)
  double horizontal_fov_deg = 60;     // of the undistorted pinhole; fy = fx, principal point
                                      // at the image centre ((width-1)/2, (height-1)/2)
  double k1 = -0.05;                  // OpenCV lens distortion, applied to every camera
  double k2 = 0.01;                   //
  double p1 = 0.0005;                 //
  double p2 = -0.0003;                //
  double k3 = 0;                      //

  // False with the reason when a field is out of range, or when the
  // distortion folds over (stops increasing with radius) inside the image.
  bool IsValid(std::string* why) const;
};

// Cameras "cam0".."camN-1" as described by `options`. Throws
// std::invalid_argument when the options are not valid.
Calibration MakeRig(const RigOptions& options);

}  // namespace scanimate::sim
