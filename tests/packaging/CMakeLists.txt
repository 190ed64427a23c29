# The Debian package (cmake/ScanimatePackaging.cmake), packed by CPack from
# this build and checked as dpkg sees it (check_deb.sh says what).
add_test(NAME debian_package
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_deb.sh ${CMAKE_BINARY_DIR}
                 ${CMAKE_CPACK_COMMAND} ${SCANIMATE_UNITS})
set_tests_properties(debian_package PROPERTIES LABELS packaging SKIP_RETURN_CODE 77 TIMEOUT 300)
