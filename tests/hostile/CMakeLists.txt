# The hostile-input suites (issue 15): the real `scanimate` program on bad
# input, one table per command and config, one ctest test per row, named by
# the row (`Retarget/HostileTest.Run/ThreadsHuge`). Registered by hand rather
# than by scanimate_add_test for NO_PRETTY_VALUES: without it ctest appends a
# byte dump of each row to its name.
add_executable(hostile_tests hostile.cc hostile_commands_test.cc hostile_acquire_test.cc
  hostile_track_test.cc)
target_link_libraries(hostile_tests PRIVATE scanimate::core
  GTest::gtest GTest::gtest_main GTest::gmock)
target_compile_definitions(hostile_tests PRIVATE
  SCANIMATE_EXE="$<TARGET_FILE:scanimate>"
  SCANIMATE_BINARY_DIR="${CMAKE_BINARY_DIR}"
  SCANIMATE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(hostile_tests scanimate)
# Each row bounds its own run (Case::timeout_s); this bounds the row's
# process, which may first write the shared inputs (about 10 s).
gtest_discover_tests(hostile_tests NO_PRETTY_VALUES DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS hostile TIMEOUT 120)
