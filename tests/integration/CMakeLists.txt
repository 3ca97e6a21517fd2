# Whole-daemon tests: hapticd as a process on simulated devices, checked over DDS (loopback).
hapticd_add_test(NAME integration_daemon_sim_test
  SOURCES daemon_sim_test.cpp
  LIBS hapticd::daemon hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
    hapticd::hand_model
  LABELS integration
  TIMEOUT 120)
target_include_directories(integration_daemon_sim_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon)
target_compile_definitions(integration_daemon_sim_test PRIVATE HAPTICD_VERSION="${PROJECT_VERSION}")
add_dependencies(integration_daemon_sim_test hapticd hapticd-mesh-import)

# hapticd-calibrate --daemon against hapticd on the simulated glove: a compliant user following
# the prompts, the hand-off, a refused file, the daemon killed mid-capture, no daemon.
hapticd_add_test(NAME integration_calibrate_daemon_test
  SOURCES calibrate_daemon_test.cpp
  LIBS hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration hapticd::hand_model
  LABELS integration
  TIMEOUT 240)
target_include_directories(integration_calibrate_daemon_test PRIVATE
  ${PROJECT_SOURCE_DIR}/tests/daemon ${PROJECT_SOURCE_DIR}/tests/daemon/dds)
add_dependencies(integration_calibrate_daemon_test hapticd hapticd-calibrate)

hapticd_add_test(NAME integration_daemon_forces_test
  SOURCES daemon_forces_test.cpp
  LIBS hapticd::daemon hapticd::daemon_dds hapticd::drivers_sim hapticd::drivers
    hapticd::calibration hapticd::hand_model
  LABELS integration
  TIMEOUT 300)
target_include_directories(integration_daemon_forces_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon)
add_dependencies(integration_daemon_forces_test hapticd hapticd-mesh-import demo-scene)
