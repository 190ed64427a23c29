#pragma once
// Calibration boards as textured props for the studio renderer: a ChArUco
// board (cv::aruco) and a plain checkerboard, each as a finely tessellated
// quad mesh with texture coordinates, its printed image, and the true 3D
// positions of its inner chessboard corners.
//
// The board frame is OpenCV's board object frame: the board lies in z = 0,
// x along the printed columns, y down the printed rows, the origin at the
// printed image's top-left corner (margin included), so z = x cross y points
// into the board: the printed face is seen from the -z side.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "scanimate/core/mesh.h"

namespace scanimate::sim {

struct BoardProp {
  Mesh mesh;                                    // #V x 3 in the board frame, z = 0
  Eigen::Matrix<double, Eigen::Dynamic, 2> uv;  // #V x 2 texture coordinates (u right,
                                                // v down, (0,0) the image's top-left corner)
  cv::Mat texture_bgr;                          // CV_8UC3, the printed face
  // True inner-corner positions in the board frame, in OpenCV's order: the
  // ChArUco corner id for MakeCharucoBoard; row by row (x fastest) for
  // MakeCheckerboard, as cv::findChessboardCorners reports them on an upright view.
  std::vector<Eigen::Vector3d> corners;
  double width_m = 0;   // printed extent, margin included
  double height_m = 0;  //
};

struct CharucoBoardOptions {
  int squares_x = 7;              // chessboard squares along x (columns)
  int squares_y = 5;              // and along y (rows)
  double square_length_m = 0.08;  // side of one square
  double marker_length_m = 0.06;  // side of an ArUco marker (< square_length_m)
  int dictionary = 0;             // cv::aruco::PREDEFINED_DICTIONARY_NAME (0 = DICT_4X4_50)
  double margin_m = 0.02;         // white border around the squares
  int pixels_per_square = 64;     // texture resolution
  int tessellation = 8;           // quads per board side (lens distortion is applied per vertex)
  bool IsValid(std::string* why) const;
};

// Throws std::invalid_argument when the options are not valid.
BoardProp MakeCharucoBoard(const CharucoBoardOptions& options);

struct CheckerboardOptions {
  int squares_x = 9;              // squares along x; inner corners (squares_x-1) x (squares_y-1)
  int squares_y = 6;              //
  double square_length_m = 0.06;  // side of one square; the top-left square is black
  double margin_m = 0.06;         // white border (the quiet zone corner finders need)
  int pixels_per_square = 32;     // texture resolution
  int tessellation = 8;           // quads per board side
  bool IsValid(std::string* why) const;
};

// Throws std::invalid_argument when the options are not valid.
BoardProp MakeCheckerboard(const CheckerboardOptions& options);

}  // namespace scanimate::sim
