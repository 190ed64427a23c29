# scanimate_add_library(NAME SOURCES ... PUBLIC_DEPS ... PRIVATE_DEPS ... [HEADERS ...])
# One library per folder: public headers under <folder>/include, sources and
# internal headers under <folder>/src. A second library in a folder names its
# public headers (HEADERS, paths relative to the folder) so that the
# public-header check compiles them against it rather than the folder's.
function(scanimate_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS;HEADERS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  add_library(scanimate::${name} ALIAS ${name})
  target_include_directories(${name}
    PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  list(TRANSFORM ARG_HEADERS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/)
  set_target_properties(${name} PROPERTIES SCANIMATE_HEADERS "${ARG_HEADERS}")
  # Every library is known by name to the dependency and public-header checks.
  set_property(GLOBAL APPEND PROPERTY SCANIMATE_LIBRARIES ${name})
endfunction()

# scanimate_check_dependencies(TABLE file EXECUTABLE target AS name)
# Called once all libraries exist: records which project library each library
# (and the program, under the name `app`) links, and registers the ctest
# `library_dependencies` that checks those edges against the table in TABLE
# (docs/conventions.md). Violations are also printed at configure time.
function(scanimate_check_dependencies)
  cmake_parse_arguments(ARG "" "TABLE;EXECUTABLE;AS" "" ${ARGN})
  get_property(libraries GLOBAL PROPERTY SCANIMATE_LIBRARIES)
  set(content "set(SCANIMATE_LIBRARIES ${libraries} ${ARG_AS})\n")
  foreach(target IN LISTS libraries ARG_EXECUTABLE)
    set(name ${target})
    if(target STREQUAL ARG_EXECUTABLE)
      set(name ${ARG_AS})
    endif()
    get_target_property(links ${target} LINK_LIBRARIES)
    set(edges "")
    foreach(link IN LISTS links)
      string(REGEX REPLACE "^scanimate::" "" link "${link}")
      if(link IN_LIST libraries OR link STREQUAL "zmq")
        list(APPEND edges ${link})
      endif()
    endforeach()
    string(APPEND content "set(links_${name} ${edges})\n")
  endforeach()
  set(links_file ${CMAKE_BINARY_DIR}/library_links.cmake)
  file(WRITE ${links_file} "${content}")
  set(check ${CMAKE_SOURCE_DIR}/cmake/CheckDependencies.cmake)
  execute_process(COMMAND ${CMAKE_COMMAND} -DLINKS=${links_file} -DTABLE=${ARG_TABLE} -P ${check}
    RESULT_VARIABLE failed OUTPUT_QUIET ERROR_VARIABLE why)
  if(failed)
    message(WARNING "library dependencies break ${ARG_TABLE}:\n${why}")
  endif()
  if(SCANIMATE_BUILD_TESTS)
    add_test(NAME library_dependencies
      COMMAND ${CMAKE_COMMAND} -DLINKS=${links_file} -DTABLE=${ARG_TABLE} -P ${check})
    set_tests_properties(library_dependencies PROPERTIES LABELS layout)
  endif()
endfunction()

# scanimate_add_test(NAME SOURCES ... DEPS ... [LABELS ...] [TIMEOUT s] [RESOURCE_LOCK name])
# A GoogleTest executable registered with ctest as one test per case. Tests
# sharing a RESOURCE_LOCK (a fixed port, a device) never run at once.
function(scanimate_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;RESOURCE_LOCK" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main GTest::gmock)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${name} PRIVATE
    SCANIMATE_SHARED_DATA="${SCANIMATE_SHARED_DATA}"
    SCANIMATE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set(properties TIMEOUT ${ARG_TIMEOUT})
  if(ARG_LABELS)
    list(APPEND properties LABELS "${ARG_LABELS}")
  endif()
  if(ARG_RESOURCE_LOCK)
    list(APPEND properties RESOURCE_LOCK ${ARG_RESOURCE_LOCK})
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES ${properties})
endfunction()
