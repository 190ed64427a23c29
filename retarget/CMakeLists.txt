scanimate_add_library(retarget
  SOURCES src/correspondences.cc src/suggest_markers.cc src/laplacian.cc src/cholmod_solver.cc src/retargeter.cc src/offline.cc src/locality_order.cc src/scan_recorder.cc src/setup_cache.cc
  PUBLIC_DEPS scanimate::core Eigen3::Eigen
  PRIVATE_DEPS scanimate::cholmod OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
# The retarget core parallelises its own loops (OpenMP); Eigen's products
# inside them must not spawn nested threads of their own.
target_compile_definitions(retarget PRIVATE EIGEN_DONT_PARALLELIZE)

# The retarget daemon (`scanimate retarget --config retarget.yaml`): `pose`
# in over ZeroMQ, the scan deformed by the retarget core, `scan` out, status
# on a control socket (docs/retargetd.md).
scanimate_add_library(retarget_daemon
  SOURCES src/retarget_daemon.cc
  PUBLIC_DEPS scanimate::core scanimate::net scanimate::retarget
  PRIVATE_DEPS nlohmann_json::nlohmann_json
  HEADERS include/scanimate/retarget/retarget_daemon.h)
