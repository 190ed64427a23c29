# Fuzzing in ctest (included by tests/CMakeLists.txt). One libFuzzer target
# per decoder, built by clang++ in a nested project (tests/fuzz/CMakeLists.txt)
# and run for SCANIMATE_FUZZ_SECONDS each over a seed corpus written at build
# time by the real encoders. Without clang++ the fuzz tests still exist and
# report themselves skipped.
set(SCANIMATE_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzz test runs (env SCANIMATE_FUZZ_SECONDS overrides at run time)")
find_program(SCANIMATE_CLANGXX NAMES clang++ clang++-14)
set(fuzz_targets silhouette pose scan mask_rle calibration session correspondences acquire_config
  command_line)

# The seed corpus: valid messages of every kind, from the GCC-built encoders.
add_executable(fuzz_write_seeds fuzz/write_seeds.cc)
target_link_libraries(fuzz_write_seeds PRIVATE scanimate::net scanimate::core scanimate::retarget opencv_imgproc)
set(fuzz_seeds ${CMAKE_CURRENT_BINARY_DIR}/fuzz-seeds)
add_custom_command(OUTPUT ${fuzz_seeds}/stamp
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${fuzz_seeds}
  COMMAND fuzz_write_seeds ${fuzz_seeds}
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_SOURCE_DIR}/systemd/etc/scanimate/acquire.yaml
    ${fuzz_seeds}/acquire_config/shipped
  COMMAND ${CMAKE_COMMAND} -E touch ${fuzz_seeds}/stamp
  DEPENDS fuzz_write_seeds ${CMAKE_SOURCE_DIR}/systemd/etc/scanimate/acquire.yaml
  COMMENT "fuzz: writing the seed corpus")
add_custom_target(fuzz_seeds ALL DEPENDS ${fuzz_seeds}/stamp)

if(SCANIMATE_CLANGXX)
  include(ExternalProject)
  set(fuzz_build ${CMAKE_CURRENT_BINARY_DIR}/fuzz-clang)
  # The app's option sources (app/CMakeLists.txt), for fuzz_command_line.
  get_property(app_option_sources GLOBAL PROPERTY SCANIMATE_APP_OPTION_SOURCES)
  string(REPLACE ";" "|" app_option_sources_bars "${app_option_sources}")
  ExternalProject_Add(scanimate_fuzzers
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/fuzz
    BINARY_DIR ${fuzz_build}
    LIST_SEPARATOR |
    # OSS-Fuzz's flags: -O1 with line tables only. Measured on the 2-core
    # machine: 172 s to build the targets against 262 s with
    # RelWithDebInfo's -O2 -g, and the stacks still name file and line.
    CMAKE_ARGS -DCMAKE_CXX_COMPILER=${SCANIMATE_CLANGXX} -DCMAKE_BUILD_TYPE=RelWithDebInfo
      "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only"
      -DSCANIMATE_SOURCE_DIR=${CMAKE_SOURCE_DIR}
      -DSCANIMATE_WIRE_GENERATED_DIR=${SCANIMATE_WIRE_GENERATED_DIR}
      "-DSCANIMATE_APP_OPTION_SOURCES=${app_option_sources_bars}"
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    DEPENDS wire_schema)
  foreach(target IN LISTS fuzz_targets)
    # Committed inputs (regressions the fuzzer once found) join the seeds.
    set(committed "")
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${target})
      set(committed ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${target})
    endif()
    add_test(NAME fuzz_${target}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzzer.sh ${fuzz_build}/fuzz_${target}
        ${fuzz_seeds}/${target} ${CMAKE_CURRENT_BINARY_DIR}/fuzz-work/${target}
        ${SCANIMATE_FUZZ_SECONDS} ${committed})
    math(EXPR fuzz_timeout "${SCANIMATE_FUZZ_SECONDS} + 120")
    set_tests_properties(fuzz_${target} PROPERTIES LABELS fuzz TIMEOUT ${fuzz_timeout})
  endforeach()
else()
  message(STATUS "clang++ not found: the fuzz tests will report themselves skipped")
  foreach(target IN LISTS fuzz_targets)
    add_test(NAME fuzz_${target}
      COMMAND sh -c "echo 'fuzz_${target}: skipped, clang++ (libFuzzer) was not found at configure time'; exit 77")
    set_tests_properties(fuzz_${target} PROPERTIES LABELS fuzz SKIP_RETURN_CODE 77)
  endforeach()
endif()
