# Whole-daemon tests: hapticd as a process on simulated devices, checked over DDS (loopback).
hapticd_add_test(NAME integration_daemon_sim_test
  SOURCES daemon_sim_test.cpp
  LIBS nlohmann_json::nlohmann_json hapticd::daemon hapticd::daemon_dds hapticd::drivers_sim
    hapticd::calibration hapticd::hand_model
  LABELS integration
  TIMEOUT 120)
target_compile_definitions(integration_daemon_sim_test PRIVATE HAPTICD_VERSION="${PROJECT_VERSION}")
add_dependencies(integration_daemon_sim_test hapticd hapticd-mesh-import)

# hapticd-calibrate --daemon against hapticd on the simulated glove: a compliant user following
# the prompts, the hand-off, a refused file, the daemon killed mid-capture, no daemon.
hapticd_add_test(NAME integration_calibrate_daemon_test
  SOURCES calibrate_daemon_test.cpp
  LIBS nlohmann_json::nlohmann_json hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
    hapticd::hand_model
  LABELS integration
  TIMEOUT 240)
add_dependencies(integration_calibrate_daemon_test hapticd hapticd-calibrate)

hapticd_add_test(NAME integration_daemon_forces_test
  SOURCES daemon_forces_test.cpp
  LIBS hapticd::daemon hapticd::daemon_dds hapticd::drivers_sim hapticd::drivers
    hapticd::calibration hapticd::hand_model
  LABELS integration
  TIMEOUT 300)
add_dependencies(integration_daemon_forces_test hapticd hapticd-mesh-import demo-scene
  hapticd-force-udp hapticd-force-bridge)
# udp_support.hpp: the bridge as a child process (AKilledUdpBridgeZeroesTheForceWithinTheBound).
target_include_directories(integration_daemon_forces_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon
  ${PROJECT_SOURCE_DIR}/daemon/src)

# Two hands in one daemon (config/hapticd-sim-2hands.ini, issue 17): each hand's side-keyed
# topics, both hands touching the demo sculpture with forces, one glove unplugged zeroing the
# forces as force.fault_zeroes says.
hapticd_add_test(NAME integration_two_hands_test
  SOURCES two_hands_test.cpp
  LIBS hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration hapticd::hand_model
  LABELS integration
  TIMEOUT 420)
add_dependencies(integration_two_hands_test hapticd hapticd-mesh-import demo-scene
  hapticd-force-sim)

# Every shipped daemon config (config/hapticd*.ini): --check passes and a short start on the
# simulated glove streams and stops cleanly; --check refuses what the start refuses.
hapticd_add_test(NAME integration_shipped_configs_test
  SOURCES shipped_configs_test.cpp
  LIBS hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration hapticd::hand_model
  LABELS integration
  TIMEOUT 120)
# config/CMakeLists.txt: the /etc/hapticd/hapticd.ini the package installs, its data paths pointing
# into this tree's config/ instead of /usr/share/hapticd.
target_compile_definitions(integration_shipped_configs_test PRIVATE
  HAPTICD_INSTALLED_CONFIG_HERE="${HAPTICD_INSTALLED_CONFIG_HERE}")
add_dependencies(integration_shipped_configs_test hapticd hapticd-mesh-import)

# hapticd/scene and hapticd-view: a late joiner gets the scene, headless Chromium against the
# daemon on simulated devices with the demo scene (self-check from the page, screenshot written to
# the build folder and checked pixel by pixel), slow/vanishing browsers and a killed viewer.
find_package(PNG REQUIRED)
hapticd_add_test(NAME integration_viewer_test
  SOURCES viewer_test.cpp
  LIBS nlohmann_json::nlohmann_json hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
    hapticd::hand_model PNG::PNG
  LABELS integration
  TIMEOUT 400)
add_dependencies(integration_viewer_test hapticd hapticd-mesh-import demo-scene hapticd-view)

# tests/support/netns.hpp: two network namespaces joined by a veth pair, netem (skipped with the
# reason where namespaces cannot be made).
hapticd_add_test(NAME integration_netns_test
  SOURCES netns_test.cpp
  LIBS hapticd::test_netns
  LABELS integration
  TIMEOUT 60)

# DDS Security between two network namespaces: hapticd on simulated devices in one, its clients in
# the other (docs/SECURITY.md, "Tests"); skipped with the reason where namespaces cannot be made.
hapticd_add_test(NAME integration_secure_network_test
  SOURCES secure_network_test.cpp
  LIBS hapticd::test_netns hapticd_keystore hapticd::daemon_dds hapticd::drivers_sim
    hapticd::calibration hapticd::hand_model
  LABELS integration
  TIMEOUT 120)
add_dependencies(integration_secure_network_test hapticd hapticd-ctl hapticd-echo
  hapticd-mesh-import)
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
  TIMEOUT 300)
add_dependencies(integration_rviz_test hapticd hapticd-mesh-import demo-scene hapticd-force-sim)
