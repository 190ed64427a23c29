# The daemons' systemd units, their user (sysusers.d) and the default
# configs under /etc/scanimate, as `cmake --install` puts them; and a check
# of the units with systemd-analyze (ctest label `systemd`).
include(GNUInstallDirs)
set(SCANIMATE_CONFIG_DIR "/etc/scanimate" CACHE PATH "Folder of the daemons' configs")
set(SCANIMATE_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE PATH
    "Where units are installed (relative: under the install prefix)")
set(SCANIMATE_SYSUSERS_DIR "lib/sysusers.d" CACHE PATH
    "Where sysusers.d entries are installed (relative: under the install prefix)")

# The installed unit runs the installed program.
set(SCANIMATE_UNIT_PROGRAM "${CMAKE_INSTALL_FULL_BINDIR}/scanimate")
configure_file(scanimate-acquire.service.in scanimate-acquire.service @ONLY)
configure_file(scanimate-track.service.in scanimate-track.service @ONLY)
configure_file(scanimate-retarget.service.in scanimate-retarget.service @ONLY)
set(SCANIMATE_UNITS scanimate-acquire.service scanimate-track.service scanimate-retarget.service
    scanimate.target PARENT_SCOPE)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/scanimate-acquire.service
              ${CMAKE_CURRENT_BINARY_DIR}/scanimate-track.service
              ${CMAKE_CURRENT_BINARY_DIR}/scanimate-retarget.service scanimate.target
        DESTINATION ${SCANIMATE_SYSTEMD_UNIT_DIR})
install(FILES sysusers.d/scanimate.conf DESTINATION ${SCANIMATE_SYSUSERS_DIR})
# A config the operator has edited is never overwritten by a reinstall (and
# the .deb lists them as conffiles: cmake/ScanimatePackaging.cmake).
set(SCANIMATE_INSTALLED_CONFIGS acquire.yaml track.yaml retarget.yaml)
set(SCANIMATE_INSTALLED_CONFIGS ${SCANIMATE_INSTALLED_CONFIGS} PARENT_SCOPE)
foreach(config_name IN LISTS SCANIMATE_INSTALLED_CONFIGS)
  install(CODE "
    set(config \"\$ENV{DESTDIR}${SCANIMATE_CONFIG_DIR}/${config_name}\")
    if(EXISTS \"\${config}\")
      message(STATUS \"Kept: \${config}\")
    else()
      file(INSTALL \"${CMAKE_CURRENT_SOURCE_DIR}/etc/scanimate/${config_name}\"
           DESTINATION \"${SCANIMATE_CONFIG_DIR}\")
    endif()")
endforeach()

if(SCANIMATE_BUILD_TESTS)
  # The same unit running the program of this build, for systemd-analyze
  # verify (which needs ExecStart's program to exist).
  set(SCANIMATE_UNIT_PROGRAM "$<TARGET_FILE:scanimate>")
  configure_file(scanimate.target check/scanimate.target COPYONLY)
  set(checked_units "")
  foreach(daemon acquire track retarget)
    configure_file(scanimate-${daemon}.service.in check/scanimate-${daemon}.service.in @ONLY)
    file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/check/scanimate-${daemon}.service
         INPUT ${CMAKE_CURRENT_BINARY_DIR}/check/scanimate-${daemon}.service.in)
    list(APPEND checked_units ${CMAKE_CURRENT_BINARY_DIR}/check/scanimate-${daemon}.service)
  endforeach()
  add_test(NAME systemd_units COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_units.sh ${checked_units})
  set_tests_properties(systemd_units PROPERTIES LABELS systemd SKIP_RETURN_CODE 77 TIMEOUT 60)
endif()
