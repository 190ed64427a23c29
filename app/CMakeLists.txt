find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# Each subcommand is <name>_options.cc (its options: the command line alone,
# which tests/fuzz builds and parses) and <name>_command.cc (running it);
# command_line.h says how to add one.
set(option_sources command_line.cc cli_checks.cc performer_options.cc
  retarget_options.cc example_options.cc sim_options.cc scan_options.cc acquire_options.cc
  record_options.cc track_options.cc session_options.cc calibrate_options.cc status_options.cc live_options.cc correspond_options.cc)
# The fuzz build (tests/fuzz) compiles the same list.
list(TRANSFORM option_sources PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/ OUTPUT_VARIABLE option_paths)
set_property(GLOBAL PROPERTY SCANIMATE_APP_OPTION_SOURCES ${option_paths})
add_executable(scanimate main.cc ${option_sources}
  retarget_command.cc example_command.cc sim_command.cc scan_command.cc acquire_command.cc
  record_command.cc track_command.cc session_command.cc calibrate_command.cc status_command.cc live_command.cc correspond_command.cc)
target_link_libraries(scanimate PRIVATE scanimate::retarget scanimate::sim scanimate::sim_camera scanimate::tracking
  scanimate::track_session scanimate::track_daemon scanimate::retarget_daemon scanimate::studio_status scanimate::live
  scanimate::acquisition scanimate::net scanimate::calibration scanimate::correspond scanimate::core CLI11::CLI11 spdlog::spdlog PkgConfig::SYSTEMD)

# `scanimate correspond` serves the page this build tree bundled (web/)
# unless an installed one sits beside the program.
if(SCANIMATE_WEB_DIST_DIR)
  set_source_files_properties(correspond_command.cc PROPERTIES
    COMPILE_DEFINITIONS SCANIMATE_WEB_DIST_DIR="${SCANIMATE_WEB_DIST_DIR}")
endif()

include(GNUInstallDirs)
install(TARGETS scanimate RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
