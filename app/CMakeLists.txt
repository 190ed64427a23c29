add_executable(scanimate main.cc retarget_command.cc example_command.cc)
target_link_libraries(scanimate PRIVATE scanimate::retarget scanimate::sim scanimate::core
  CLI11::CLI11 spdlog::spdlog)
