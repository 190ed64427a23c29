add_executable(scanimate main.cc retarget_command.cc example_command.cc sim_command.cc scan_command.cc
  performer_options.cc)
target_link_libraries(scanimate PRIVATE scanimate::retarget scanimate::sim scanimate::tracking scanimate::core
  CLI11::CLI11 spdlog::spdlog)
