scanimate_add_test(retarget_tests SOURCES correspondences_test.cc retargeter_test.cc reliability_test.cc constraints_test.cc fixed_components_test.cc setup_cache_test.cc DEPS scanimate::retarget scanimate::sim)
# Its own binary: it interposes malloc to count allocations.
scanimate_add_test(retarget_allocation_tests SOURCES allocation_test.cc
  DEPS scanimate::retarget scanimate::sim)
# The retarget daemon (`scanimate retarget --config`): on loopback ZeroMQ
# sockets, and the real program under SIGTERM.
scanimate_add_test(retarget_daemon_tests SOURCES retarget_daemon_test.cc
  DEPS scanimate::retarget_daemon scanimate::sim scanimate::tracking nlohmann_json::nlohmann_json
  TIMEOUT 180)
target_compile_definitions(retarget_daemon_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
add_dependencies(retarget_daemon_tests scanimate)
