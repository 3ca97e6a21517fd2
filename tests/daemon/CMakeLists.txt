hapticd_add_test(NAME daemon_config_test
  SOURCES config_test.cpp
  LIBS hapticd::daemon)

hapticd_add_test(NAME daemon_loop_test
  SOURCES loop_test.cpp
  LIBS hapticd::daemon
  LABELS threads)
target_include_directories(daemon_loop_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

hapticd_add_test(NAME daemon_servo_test
  SOURCES servo_test.cpp
  LIBS hapticd::daemon hapticd::test_support
  LABELS threads)
target_include_directories(daemon_servo_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

# Runs the hapticd executable.
hapticd_add_test(NAME daemon_process_test
  SOURCES daemon_test.cpp
  LIBS hapticd::daemon hapticd_keystore
  LABELS integration
  TIMEOUT 120)
add_dependencies(daemon_process_test hapticd hapticd-ctl)

hapticd_add_test(NAME daemon_acquisition_test
  SOURCES acquisition_test.cpp
  LIBS hapticd::daemon hapticd::drivers_sim
  LABELS threads)
target_include_directories(daemon_acquisition_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

hapticd_add_test(NAME daemon_service_test
  SOURCES service_test.cpp
  LIBS hapticd::daemon)
add_dependencies(daemon_service_test hapticd)

add_subdirectory(dds)

hapticd_add_test(NAME daemon_dds_bridge_test
  SOURCES dds_bridge_test.cpp
  LIBS hapticd::daemon)
target_include_directories(daemon_dds_bridge_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

# The stage adapters of daemon/src/modules.cpp built from a configuration, without the servo.
hapticd_add_test(NAME daemon_modules_test
  SOURCES modules_test.cpp
  LIBS hapticd::daemon hapticd::test_support)
target_include_directories(daemon_modules_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

# The servo tick with the force stage build_modules() makes, on fakes and a clock of the test's
# own: every check of config/force_control.ini fires, bounded from the last good sample.
hapticd_add_test(NAME daemon_force_safety_test
  SOURCES force_safety_test.cpp
  LIBS hapticd::daemon hapticd::test_support
  LABELS threads)
target_include_directories(daemon_force_safety_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

# The reload's table of restart-only settings (daemon/src/reload.cpp).
hapticd_add_test(NAME daemon_reload_test
  SOURCES reload_test.cpp
  LIBS hapticd::daemon)
target_include_directories(daemon_reload_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

# hapticd/scene's content: display budget and decimation, ids, poses, materials.
hapticd_add_test(NAME daemon_scene_view_test
  SOURCES scene_view_test.cpp
  LIBS hapticd::daemon)
target_include_directories(daemon_scene_view_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
# Level of detail and scale switches while touching, through the servo tick with the real touch
# and force stages: the proxy stays outside, the force follows its rate limits.
hapticd_add_test(NAME daemon_view_switch_test
  SOURCES view_switch_test.cpp
  LIBS hapticd::daemon hapticd::test_support)
target_include_directories(daemon_view_switch_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
# The daemon's calibration loader on files hapticd-calibrate import wrote, and on foreign files.
hapticd_add_test(NAME daemon_calibration_import_test
  SOURCES calibration_import_test.cpp
  LIBS hapticd::daemon hapticd::test_support
  LABELS tool)
target_include_directories(daemon_calibration_import_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
add_dependencies(daemon_calibration_import_test hapticd-calibrate)
# The force-device plug-in loader (daemon/src/force_plugin.cpp) on the sim plug-in and on small
# test plug-ins in C (plugins/test_plugin.c): a good one with knobs for misbehaviour, and the
# variants the loader must refuse.
hapticd_add_force_plugin(NAME test-good SOURCES plugins/test_plugin.c)
hapticd_add_force_plugin(NAME test-wrong-version SOURCES plugins/test_plugin.c
  DEFINITIONS TP_WRONG_VERSION)
hapticd_add_force_plugin(NAME test-refuses SOURCES plugins/test_plugin.c DEFINITIONS TP_REFUSES)
hapticd_add_force_plugin(NAME test-no-entry SOURCES plugins/test_plugin.c DEFINITIONS TP_NO_ENTRY)
hapticd_add_force_plugin(NAME test-null-write SOURCES plugins/test_plugin.c
  DEFINITIONS TP_NULL_WRITE)
set(_test_plugin_targets hapticd-force-test-good hapticd-force-test-wrong-version
  hapticd-force-test-refuses hapticd-force-test-no-entry hapticd-force-test-null-write)
hapticd_add_test(NAME daemon_force_plugin_test
  SOURCES force_plugin_test.cpp
  LIBS hapticd::daemon hapticd::test_support ${CMAKE_DL_LIBS})
if(TARGET daemon_force_plugin_test)
  target_include_directories(daemon_force_plugin_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
  add_dependencies(daemon_force_plugin_test ${_test_plugin_targets})
endif()
# The udp force-device plug-in and hapticd-force-bridge on loopback (docs/FORCE_DEVICES.md).
hapticd_add_test(NAME daemon_force_udp_test
  SOURCES force_udp_test.cpp
  LIBS hapticd::daemon hapticd::force_control hapticd::test_support ${CMAKE_DL_LIBS}
  LABELS threads TIMEOUT 300)
if(TARGET daemon_force_udp_test)
  target_include_directories(daemon_force_udp_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
  add_dependencies(daemon_force_udp_test hapticd-force-udp hapticd-force-sim hapticd-force-bridge)
endif()
# The same across two network namespaces joined by a veth, with netem (tests/support/netns.hpp;
# skipped with the reason where namespaces or sch_netem are unavailable).
hapticd_add_test(NAME daemon_force_udp_netns_test
  SOURCES force_udp_netns_test.cpp
  LIBS hapticd::daemon hapticd::force_control hapticd::test_support hapticd::test_netns
    ${CMAKE_DL_LIBS}
  LABELS integration TIMEOUT 300)
if(TARGET daemon_force_udp_netns_test)
  target_include_directories(daemon_force_udp_netns_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
  add_dependencies(daemon_force_udp_netns_test hapticd-force-udp hapticd-force-sim
    hapticd-force-bridge)
endif()
# The vht plug-in (force_control/plugins/vht_plugin.cpp) built against a clean-room stand-in of
# the vendor SDK (vht_standin/: headers and a library written from the spec's facts, recording
# every call), so the adapter's call order, clamping, modes and faults are tested where no SDK is.
add_library(vht_standin SHARED vht_standin/standin.cpp)
target_include_directories(vht_standin PUBLIC vht_standin/include)
set_target_properties(vht_standin PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
target_link_libraries(vht_standin PRIVATE hapticd_warnings)
hapticd_add_vht_plugin(NAME vht-standin HEADERS vht_standin/vht.hpp LIBS vht_standin)
hapticd_add_test(NAME daemon_vht_plugin_test
  SOURCES vht_plugin_test.cpp
  LIBS hapticd::daemon hapticd::test_support vht_standin ${CMAKE_DL_LIBS}
  LABELS threads TIMEOUT 300)
if(TARGET daemon_vht_plugin_test)
  target_include_directories(daemon_vht_plugin_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
  add_dependencies(daemon_vht_plugin_test hapticd-force-vht-standin)
endif()

# The daemon's own [record] (daemon/src/recording.cpp) on a participant of the test's own: its
# size limits hold within one sample when one pass takes thousands of queued samples.
hapticd_add_test(NAME daemon_recording_test
  SOURCES recording_test.cpp
  LIBS hapticd::daemon
  LABELS dds)
target_include_directories(daemon_recording_test PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
