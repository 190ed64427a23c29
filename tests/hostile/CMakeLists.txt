# The hostile-input suites (issue 15): the real `scanimate` program on bad
# input, one table per command and config, one ctest test per row.
scanimate_add_test(hostile_tests
  SOURCES hostile.cc hostile_commands_test.cc hostile_acquire_test.cc
  DEPS scanimate::core opencv_imgcodecs LABELS hostile TIMEOUT 120)
target_compile_definitions(hostile_tests PRIVATE
  SCANIMATE_EXE="$<TARGET_FILE:scanimate>"
  SCANIMATE_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(hostile_tests scanimate)
