# The appliance's Debian package: `cpack -G DEB` in a build folder (or
# `cmake --build build --target package`) packs what `cmake --install`
# installs (the program, the systemd units and target, the sysusers.d entry
# and the default configs under /etc/scanimate) into
# scanimate_<version>_<arch>.deb. docs/packaging.md says how to install it.
#
# The dependencies are Debian package names, found by dpkg-shlibdeps from
# the libraries the program links (never a hand-kept list that drifts).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME scanimate)
set(CPACK_PACKAGE_VENDOR "scanimate")
set(CPACK_PACKAGE_CONTACT "scanimate developers <scanimate@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "marker-less capture studio: cameras to a tracked template to a deformed body scan")
set(CPACK_PACKAGE_DESCRIPTION
    "Acquisition, tracker and retarget daemons of an eight-camera marker-less capture studio, under systemd.")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
# The package installs where the build was configured to install
# (CMAKE_INSTALL_PREFIX: /usr for a package, `scripts/package` sets it),
# because the units name the program by its installed path. The configs go
# to /etc/scanimate whatever the prefix: installed with DESTDIR, so that
# packing never writes into this machine's /etc.
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_SET_DESTDIR ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION video)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# systemd-sysusers (the daemons' user) is run by the postinst.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
# The configs an operator edits are conffiles: dpkg keeps their edits on upgrade.
set(scanimate_conffiles "")
foreach(config_name IN LISTS SCANIMATE_INSTALLED_CONFIGS)
  string(APPEND scanimate_conffiles "${SCANIMATE_CONFIG_DIR}/${config_name}\n")
endforeach()
file(WRITE ${CMAKE_BINARY_DIR}/debian/conffiles "${scanimate_conffiles}")
configure_file(${CMAKE_SOURCE_DIR}/cmake/debian/postinst ${CMAKE_BINARY_DIR}/debian/postinst COPYONLY)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${CMAKE_BINARY_DIR}/debian/conffiles;${CMAKE_BINARY_DIR}/debian/postinst")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
include(CPack)
