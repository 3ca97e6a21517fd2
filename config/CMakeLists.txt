# Install rules of the shipped data, configuration and system integration (docs/DEPLOY.md). With
# CMAKE_INSTALL_PREFIX=/usr (tools/package):
#   /etc/hapticd/hapticd.ini, force_control.ini     configuration (the package's conffiles)
#   /usr/share/hapticd/                             profiles, constraints, poses, motions, paths, DDS
#                                                   config, calibration template, the demo scene,
#                                                   hapticd-sim.ini (runs on simulated devices)
#   /usr/lib/systemd/system/hapticd.service         the unit
#   /usr/lib/sysusers.d/hapticd.conf                the hapticd system user
#   /usr/lib/udev/rules.d/70-hapticd.rules          groups, latency timer, /dev/cyberglove-SERIAL
# Calibrations live under /var/lib/hapticd/calibrations/, made by the unit (StateDirectory).
include(GNUInstallDirs)

set(HAPTICD_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/hapticd)
set(HAPTICD_INSTALL_FULL_DATADIR ${CMAKE_INSTALL_FULL_DATADIR}/hapticd)
set(HAPTICD_INSTALL_FULL_CONFDIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/hapticd)

foreach(dir calibration devices dds hand motions paths poses)
  install(DIRECTORY ${dir}/ DESTINATION ${HAPTICD_INSTALL_DATADIR}/${dir})
endforeach()
install(FILES hapticd-sim.ini force_control.ini DESTINATION ${HAPTICD_INSTALL_DATADIR})
# The demo scene as the build generates it (tools/make-demo-scene: demo.ini beside its meshes).
if(DEFINED HAPTICD_DEMO_SCENE_DIR)
  install(FILES ${HAPTICD_DEMO_SCENE} scenes/README.md DESTINATION ${HAPTICD_INSTALL_DATADIR}/scenes)
  install(DIRECTORY ${HAPTICD_DEMO_SCENE_DIR}/meshes DESTINATION ${HAPTICD_INSTALL_DATADIR}/scenes)
endif()

# /etc/hapticd/hapticd.ini: config/hapticd.ini with its data paths (the profile and constraints
# keys, relative to config/ in the repository) pointing into the data folder; everything else,
# comments included, as shipped. force_control.ini sits beside it (settings, a conffile too).
function(hapticd_installed_config in out datadir)
  file(READ ${in} text)
  string(REGEX REPLACE "\n(profile|constraints_file|config_file) = ([^/\n][^\n]*)" "\n\\1 = ${datadir}/\\2"
    text "${text}")
  string(REPLACE "; Relative paths are resolved against the folder of this file."
    "; Relative paths are resolved against the folder of this file (/etc/hapticd); the shipped\n; data is in ${datadir}." text "${text}")
  file(WRITE ${out} "${text}")
endfunction()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS hapticd.ini)
hapticd_installed_config(${CMAKE_CURRENT_SOURCE_DIR}/hapticd.ini
  ${CMAKE_CURRENT_BINARY_DIR}/installed/hapticd.ini ${HAPTICD_INSTALL_FULL_DATADIR})
# The same rewrite onto this source tree's config/, for the test that --check passes on it.
hapticd_installed_config(${CMAKE_CURRENT_SOURCE_DIR}/hapticd.ini
  ${CMAKE_CURRENT_BINARY_DIR}/installed-here/hapticd.ini ${CMAKE_CURRENT_SOURCE_DIR})
set(HAPTICD_INSTALLED_CONFIG_HERE ${CMAKE_CURRENT_BINARY_DIR}/installed-here/hapticd.ini
  CACHE INTERNAL "")
# Absolute: /etc, not below the prefix (GNUInstallDirs maps the prefix /usr to /etc).
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/installed/hapticd.ini force_control.ini
  DESTINATION ${HAPTICD_INSTALL_FULL_CONFDIR})

install(FILES hapticd.service DESTINATION lib/systemd/system)
install(FILES deploy/hapticd.sysusers.conf DESTINATION lib/sysusers.d RENAME hapticd.conf)
install(FILES deploy/70-hapticd.rules DESTINATION lib/udev/rules.d)

# The Debian package's maintainer scripts and conffiles (CPack DEB, top-level CMakeLists.txt).
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/deb/conffiles
  "${HAPTICD_INSTALL_FULL_CONFDIR}/hapticd.ini\n${HAPTICD_INSTALL_FULL_CONFDIR}/force_control.ini\n")
set(HAPTICD_DEB_CONTROL_EXTRA
  ${CMAKE_CURRENT_BINARY_DIR}/deb/conffiles ${CMAKE_CURRENT_SOURCE_DIR}/deploy/deb/postinst
  ${CMAKE_CURRENT_SOURCE_DIR}/deploy/deb/prerm ${CMAKE_CURRENT_SOURCE_DIR}/deploy/deb/postrm
  CACHE INTERNAL "")

# /usr/share/doc/hapticd: the copyright file and the (native) package's changelog, gzipped
# reproducibly (-n: no name or time stamp).
execute_process(COMMAND gzip -9nc ${CMAKE_CURRENT_SOURCE_DIR}/deploy/deb/changelog
  OUTPUT_FILE ${CMAKE_CURRENT_BINARY_DIR}/deb/changelog.gz COMMAND_ERROR_IS_FATAL ANY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS deploy/deb/changelog)
install(FILES deploy/deb/copyright ${CMAKE_CURRENT_BINARY_DIR}/deb/changelog.gz
  DESTINATION ${CMAKE_INSTALL_DOCDIR})
