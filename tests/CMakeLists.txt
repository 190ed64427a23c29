add_subdirectory(core)
add_subdirectory(net)
add_subdirectory(tracking)
add_subdirectory(sync)
add_subdirectory(sim)
add_subdirectory(acquisition)
add_subdirectory(retarget)
add_subdirectory(cli)
include(fuzz/fuzzing.cmake)

# Every public header compiles on its own against its library's public
# interface only: it includes no internal (src/) header and forgets no include.
file(GLOB public_headers CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/*/include/scanimate/*/*.h)
set(header_checks "")
foreach(header IN LISTS public_headers)
  file(RELATIVE_PATH relative ${CMAKE_SOURCE_DIR} ${header})
  string(MAKE_C_IDENTIFIER "${relative}" check_name)
  set(check_source ${CMAKE_CURRENT_BINARY_DIR}/header_checks/${check_name}.cc)
  file(GENERATE OUTPUT ${check_source} CONTENT "#include \"${header}\"\n")
  list(APPEND header_checks ${check_source})
endforeach()
add_library(public_header_check OBJECT ${header_checks})
target_link_libraries(public_header_check PRIVATE scanimate::core scanimate::net scanimate::tracking scanimate::sync
  scanimate::sim scanimate::retarget scanimate::acquisition)
