# Tests of the correspond page (web/correspond/README.md). web/ must be added
# before tests/: it gives SCANIMATE_NODE, SCANIMATE_WEB_DIST_DIR and
# SCANIMATE_WEB_NODE_MODULES, and leaves them unset without node and npm.
if(NOT SCANIMATE_WEB_DIST_DIR)
  message(STATUS "tests/web: the correspond page is not built (no node or npm): its tests are left out")
  return()
endif()

# The page's DOM-free modules under node alone.
add_test(NAME correspond_web_unit COMMAND ${SCANIMATE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/correspond_unit_test.mjs)
set_tests_properties(correspond_web_unit PROPERTIES LABELS web TIMEOUT 60)

# The page in headless Chromium against the real server: a one-frame
# simulated session (its template) and a generated 20 K-triangle scan first.
set(work ${CMAKE_CURRENT_BINARY_DIR}/correspond_web)
add_test(NAME correspond_web_fixture
  COMMAND sh -c "rm -rf \"$1\" && mkdir -p \"$1\" \
&& \"$2\" sim --out \"$1/session\" --frames 1 --cameras 1 --width 32 --height 32 --triangles 20000 \
&& \"$2\" scan --out \"$1/scan\" --triangles 20000 --performer short_heavy"
          sh ${work} $<TARGET_FILE:scanimate>)
set_tests_properties(correspond_web_fixture PROPERTIES FIXTURES_SETUP correspond_web LABELS web TIMEOUT 120)

add_test(NAME correspond_web_browser
  COMMAND ${SCANIMATE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/correspond_test.mjs
          --scanimate $<TARGET_FILE:scanimate>
          --template ${work}/session --scan ${work}/scan/scan.ply --work ${work}/run
          --web-root ${SCANIMATE_WEB_DIST_DIR} --node-modules ${SCANIMATE_WEB_NODE_MODULES})
# 77: no Chromium (apt-get install chromium) or no playwright-core.
set_tests_properties(correspond_web_browser PROPERTIES
  FIXTURES_REQUIRED correspond_web SKIP_RETURN_CODE 77 LABELS web TIMEOUT 240)
