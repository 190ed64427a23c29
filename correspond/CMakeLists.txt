# The correspondence tools (`scanimate correspond`, docs/correspond.md): a
# library of its own because it needs both the tracker's skeleton (to pose
# the template onto a scan) and the retarget core (to check and preview the
# markers), which know nothing of each other.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

scanimate_add_library(correspond
  SOURCES src/articulated_template.cc src/mesh_geometry.cc src/point_index.cc src/suggest.cc
          src/review.cc src/preview.cc src/template_files.cc src/server.cc
  PUBLIC_DEPS scanimate::core scanimate::retarget scanimate::tracking Eigen3::Eigen Ceres::ceres
  PRIVATE_DEPS opencv_flann PkgConfig::HTTPLIB nlohmann_json::nlohmann_json spdlog::spdlog
  HEADERS include/scanimate/correspond/articulated_template.h
          include/scanimate/correspond/suggest.h
          include/scanimate/correspond/review.h
          include/scanimate/correspond/preview.h
          include/scanimate/correspond/template_files.h
          include/scanimate/correspond/server.h)
