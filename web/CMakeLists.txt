# The browser page of `scanimate correspond` (web/correspond/README.md),
# bundled with esbuild from the pinned package-lock.json. Everything is built
# in this folder's build folder; the source tree stays clean.
#
# Gives, when node and npm are found:
#   target   correspond_web (in ALL): the bundle in SCANIMATE_WEB_DIST_DIR
#   variable SCANIMATE_WEB_DIST_DIR (cache, internal): the folder holding
#            index.html, app.js and style.css, also the target's property of
#            that name (readable before this folder is added, through
#            $<TARGET_PROPERTY:correspond_web,SCANIMATE_WEB_DIST_DIR>)
#   install  that folder to ${CMAKE_INSTALL_DATADIR}/scanimate/web/correspond
#   variable SCANIMATE_WEB_NODE_MODULES (cache, internal): the node_modules
#            that `npm ci` fills (three, esbuild, playwright-core), for the
#            browser test
# and nothing (one message) when they are not.

find_program(SCANIMATE_NODE node)
find_program(SCANIMATE_NPM npm)
if(NOT SCANIMATE_NODE OR NOT SCANIMATE_NPM)
  message(STATUS "web: node or npm not found: the correspond page (correspond_web) is not built")
  unset(SCANIMATE_WEB_DIST_DIR CACHE)
  unset(SCANIMATE_WEB_NODE_MODULES CACHE)
  return()
endif()

include(GNUInstallDirs)

set(source_dir ${CMAKE_CURRENT_SOURCE_DIR}/correspond)
set(work_dir ${CMAKE_CURRENT_BINARY_DIR}/correspond)
set(dist_dir ${work_dir}/dist)
file(MAKE_DIRECTORY ${work_dir})

# npm ci only when package.json or the lock file changes. --ignore-scripts:
# no package needs one (esbuild's binary comes as an optional dependency), and
# none then runs with the builder's rights.
add_custom_command(
  OUTPUT ${work_dir}/npm-ci.stamp
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${source_dir}/package.json ${source_dir}/package-lock.json ${work_dir}
  COMMAND ${SCANIMATE_NPM} ci --no-audit --no-fund --ignore-scripts
  COMMAND ${CMAKE_COMMAND} -E touch ${work_dir}/npm-ci.stamp
  WORKING_DIRECTORY ${work_dir}
  DEPENDS ${source_dir}/package.json ${source_dir}/package-lock.json
  COMMENT "npm ci: the correspond page's packages (three, esbuild, playwright-core)"
  VERBATIM)

file(GLOB page_sources CONFIGURE_DEPENDS ${source_dir}/src/*.js)
set(dist_files ${dist_dir}/index.html ${dist_dir}/app.js ${dist_dir}/style.css)
add_custom_command(
  OUTPUT ${dist_files}
  COMMAND ${SCANIMATE_NODE} ${source_dir}/build.mjs ${dist_dir} --node-modules ${work_dir}/node_modules
  DEPENDS ${work_dir}/npm-ci.stamp ${source_dir}/build.mjs ${source_dir}/index.html ${source_dir}/style.css
          ${page_sources}
  COMMENT "Bundling the correspond page into ${dist_dir}"
  VERBATIM)

add_custom_target(correspond_web ALL DEPENDS ${dist_files})
set_target_properties(correspond_web PROPERTIES SCANIMATE_WEB_DIST_DIR ${dist_dir})
set(SCANIMATE_WEB_DIST_DIR ${dist_dir} CACHE INTERNAL "The bundled correspond page: index.html, app.js, style.css")
set(SCANIMATE_WEB_NODE_MODULES ${work_dir}/node_modules CACHE INTERNAL "node_modules of the correspond page (playwright-core for its test)")

install(DIRECTORY ${dist_dir}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/scanimate/web/correspond)
