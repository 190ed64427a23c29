find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

add_executable(scanimate main.cc cli_checks.cc retarget_command.cc example_command.cc sim_command.cc scan_command.cc
  performer_options.cc acquire_command.cc record_command.cc track_command.cc)
target_link_libraries(scanimate PRIVATE scanimate::retarget scanimate::sim scanimate::sim_camera scanimate::tracking
  scanimate::track_session scanimate::track_daemon
  scanimate::acquisition scanimate::net scanimate::core CLI11::CLI11 spdlog::spdlog PkgConfig::SYSTEMD)

include(GNUInstallDirs)
install(TARGETS scanimate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
