# The scanimate program as a user runs it: exit codes, messages, files.
scanimate_add_test(cli_tests SOURCES cli_test.cc
  DEPS scanimate::retarget scanimate::core nlohmann_json::nlohmann_json LABELS cli)
target_compile_definitions(cli_tests PRIVATE
  SCANIMATE_EXE="$<TARGET_FILE:scanimate>"
  SCANIMATE_BINARY_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(cli_tests scanimate)
