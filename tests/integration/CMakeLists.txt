# Whole-daemon tests: hapticd as a process on simulated devices, checked over DDS (loopback).
# hapticd_integration_test(STEM TIMEOUT s [LIBS ...] [INCLUDES ...] [DEFINITIONS ...]
#                          [DEPENDS ...]): the test integration_STEM_test of STEM_test.cpp,
# labelled integration, linked to what a test of the daemon on simulated devices over DDS needs
# (daemon_dds, drivers_sim, calibration, hand_model) after LIBS; the rest as for hapticd_add_test.
function(hapticd_integration_test stem)
  cmake_parse_arguments(I "" "TIMEOUT" "LIBS;INCLUDES;DEFINITIONS;DEPENDS" ${ARGN})
  hapticd_add_test(NAME integration_${stem}_test SOURCES ${stem}_test.cpp LABELS integration
    LIBS ${I_LIBS} hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
      hapticd::hand_model
    TIMEOUT ${I_TIMEOUT} INCLUDES ${I_INCLUDES} DEFINITIONS ${I_DEFINITIONS} DEPENDS ${I_DEPENDS}
    ${I_UNPARSED_ARGUMENTS})
endfunction()

hapticd_integration_test(daemon_sim TIMEOUT 120 LIBS nlohmann_json::nlohmann_json hapticd::daemon
  DEPENDS hapticd hapticd-mesh-import
  DEFINITIONS HAPTICD_VERSION="${PROJECT_VERSION}")

# hapticd-calibrate --daemon against hapticd on the simulated glove: a compliant user following
# the prompts, the hand-off, a refused file, the daemon killed mid-capture, no daemon.
hapticd_integration_test(calibrate_daemon TIMEOUT 240 LIBS nlohmann_json::nlohmann_json
  DEPENDS hapticd hapticd-calibrate)

hapticd_integration_test(daemon_forces TIMEOUT 300 LIBS hapticd::daemon hapticd::drivers
  DEPENDS hapticd hapticd-mesh-import demo-scene hapticd-force-udp hapticd-force-bridge
  # udp_support.hpp: the bridge as a child process (AKilledUdpBridgeZeroesTheForceWithinTheBound).
  INCLUDES ${PROJECT_SOURCE_DIR}/tests/daemon ${PROJECT_SOURCE_DIR}/daemon/src)

# Two hands in one daemon (config/hapticd-sim-2hands.ini, issue 17): each hand's side-keyed
# topics, both hands touching the demo sculpture with forces, one glove unplugged zeroing the
# forces as force.fault_zeroes says.
hapticd_integration_test(two_hands TIMEOUT 420 LIBS hapticd::force_control
  DEPENDS hapticd hapticd-mesh-import demo-scene hapticd-force-sim)

# Every shipped daemon config (config/hapticd*.ini): --check passes and a short start on the
# simulated glove streams and stops cleanly; --check refuses what the start refuses.
# HAPTICD_INSTALLED_CONFIG_HERE (config/CMakeLists.txt): the /etc/hapticd/hapticd.ini the package
# installs, its data paths pointing into this tree's config/ instead of /usr/share/hapticd.
hapticd_integration_test(shipped_configs TIMEOUT 120
  DEPENDS hapticd hapticd-mesh-import
  DEFINITIONS HAPTICD_INSTALLED_CONFIG_HERE="${HAPTICD_INSTALLED_CONFIG_HERE}")

# hapticd/scene and hapticd-view: a late joiner gets the scene, headless Chromium against the
# daemon on simulated devices with the demo scene (self-check from the page, screenshot written to
# the build folder and checked pixel by pixel), slow/vanishing browsers and a killed viewer.
find_package(PNG REQUIRED)
hapticd_integration_test(viewer TIMEOUT 400 LIBS nlohmann_json::nlohmann_json PNG::PNG
  DEPENDS hapticd hapticd-mesh-import demo-scene hapticd-view)

# tests/support/netns.hpp: two network namespaces joined by a veth pair, netem (skipped with the
# reason where namespaces cannot be made).
hapticd_add_test(NAME integration_netns_test
  SOURCES netns_test.cpp
  LIBS hapticd::test_netns hapticd::common
  LABELS integration
  TIMEOUT 60)

# DDS Security between two network namespaces: hapticd on simulated devices in one, its clients in
# the other (docs/SECURITY.md, "Tests"); skipped with the reason where namespaces cannot be made.
# 300 s: room for a test's own bounded waits to fire first (on the impaired network: the daemon's
# start 30 s, hapticd-echo 12 s, then a reply to a command or hapticd-ctl status within
# scaled(60 s), 120 s under ASan, where one lost discovery packet costs SPDPInterval's 30 s), so
# that a stalled step fails with its message and the daemon's log instead of being killed
# without either (120 s did that once under ASan).
hapticd_integration_test(secure_network TIMEOUT 300 LIBS hapticd::test_netns hapticd_keystore
  DEPENDS hapticd hapticd-ctl hapticd-echo hapticd-mesh-import)
# What RViz2 reads (rt/robot_description, rt/tf, rt/tf_static, rt/hapticd/markers,
# rt/hapticd/scene_markers), read by a subscriber whose types are generated from its own IDL,
# written from the standard ROS 2 message definitions (ros_msgs/ros_standard.idl), never from
# daemon/dds/idl: this binary links none of daemon/dds. The URDF is parsed by libxml2.
find_package(LibXml2 REQUIRED)
find_package(CycloneDDS REQUIRED)
idlc_generate(TARGET hapticd_test_ros_standard_idl
  FILES ros_msgs/ros_standard.idl
  DEFAULT_EXTENSIBILITY final)
hapticd_add_test(NAME integration_rviz_test
  SOURCES rviz_test.cpp
  LIBS hapticd_test_ros_standard_idl CycloneDDS::ddsc LibXml2::LibXml2 hapticd::collision
    hapticd::drivers_sim hapticd::calibration
  LABELS integration
  TIMEOUT 300
  DEPENDS hapticd hapticd-mesh-import demo-scene hapticd-force-sim)
