scanimate_add_test(correspond_tests SOURCES correspond_test.cc
  DEPS scanimate::correspond scanimate::sim TIMEOUT 300)
# The server on loopback sockets, and the real program.
scanimate_add_test(correspond_server_tests SOURCES server_test.cc
  DEPS scanimate::correspond scanimate::sim PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
  TIMEOUT 300)
target_compile_definitions(correspond_server_tests PRIVATE SCANIMATE_EXE="$<TARGET_FILE:scanimate>")
add_dependencies(correspond_server_tests scanimate)
