# hapticd_daemon_test(STEM ARGS...): the test daemon_STEM_test of STEM_test.cpp, a test of the
# daemon's internals (daemon/src on its include path); ARGS (LIBS, LABELS, TIMEOUT, DEPENDS) as
# for hapticd_add_test.
function(hapticd_daemon_test stem)
  hapticd_add_test(NAME daemon_${stem}_test SOURCES ${stem}_test.cpp
    INCLUDES ${PROJECT_SOURCE_DIR}/daemon/src ${ARGN})
endfunction()

hapticd_add_test(NAME daemon_config_test
  SOURCES config_test.cpp
  LIBS hapticd::daemon)

hapticd_daemon_test(loop LIBS hapticd::daemon LABELS threads)

hapticd_daemon_test(servo LIBS hapticd::daemon hapticd::test_support LABELS threads)

# tests/support's LoopThread and GloveFeeder, the stand-in threads the servo and udp tests run on.
hapticd_daemon_test(glove_feeder LIBS hapticd::daemon hapticd::test_support LABELS threads)

# Runs the hapticd executable.
hapticd_add_test(NAME daemon_process_test
  SOURCES daemon_test.cpp
  LIBS hapticd::daemon hapticd_keystore
  LABELS integration
  TIMEOUT 120
  DEPENDS hapticd hapticd-ctl)

hapticd_daemon_test(acquisition LIBS hapticd::daemon hapticd::drivers_sim LABELS threads)

hapticd_add_test(NAME daemon_service_test
  SOURCES service_test.cpp
  LIBS hapticd::daemon
  DEPENDS hapticd)

add_subdirectory(dds)

hapticd_daemon_test(dds_bridge LIBS hapticd::daemon)

# The stage adapters of daemon/src/modules.cpp built from a configuration, without the servo.
hapticd_daemon_test(modules LIBS hapticd::daemon hapticd::test_support)

# The servo tick with the force stage build_modules() makes, on fakes and a clock of the test's
# own: every check of config/force_control.ini fires, bounded from the last good sample.
hapticd_daemon_test(force_safety LIBS hapticd::daemon hapticd::test_support LABELS threads)

# The reload's table of restart-only settings (daemon/src/reload.cpp).
hapticd_daemon_test(reload LIBS hapticd::daemon)

# hapticd/scene's content: display budget and decimation, ids, poses, materials.
hapticd_daemon_test(scene_view LIBS hapticd::daemon)
# Level of detail and scale switches while touching, through the servo tick with the real touch
# and force stages: the proxy stays outside, the force follows its rate limits.
hapticd_daemon_test(view_switch LIBS hapticd::daemon hapticd::test_support)
# The daemon's calibration loader on files hapticd-calibrate import wrote, and on foreign files.
hapticd_daemon_test(calibration_import LIBS hapticd::daemon hapticd::test_support
  LABELS tool
  DEPENDS hapticd-calibrate)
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
hapticd_daemon_test(force_plugin LIBS hapticd::daemon hapticd::test_support ${CMAKE_DL_LIBS}
  DEPENDS ${_test_plugin_targets})
# The udp force-device plug-in and hapticd-force-bridge on loopback (docs/FORCE_DEVICES.md).
hapticd_daemon_test(force_udp
  LIBS hapticd::daemon hapticd::force_control hapticd::test_support ${CMAKE_DL_LIBS}
  LABELS threads TIMEOUT 300
  DEPENDS hapticd-force-udp hapticd-force-sim hapticd-force-bridge)
# The same across two network namespaces joined by a veth, with netem (tests/support/netns.hpp;
# skipped with the reason where namespaces or sch_netem are unavailable).
hapticd_daemon_test(force_udp_netns
  LIBS hapticd::daemon hapticd::force_control hapticd::test_support hapticd::test_netns
    ${CMAKE_DL_LIBS}
  LABELS integration TIMEOUT 300
  DEPENDS hapticd-force-udp hapticd-force-sim hapticd-force-bridge)
# The vht plug-in (force_control/plugins/vht_plugin.cpp) built against a clean-room stand-in of
# the vendor SDK (vht_standin/: headers and a library written from the spec's facts, recording
# every call), so the adapter's call order, clamping, modes and faults are tested where no SDK is.
add_library(vht_standin SHARED vht_standin/standin.cpp)
target_include_directories(vht_standin PUBLIC vht_standin/include)
set_target_properties(vht_standin PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
target_link_libraries(vht_standin PRIVATE hapticd_warnings)
hapticd_add_vht_plugin(NAME vht-standin HEADERS vht_standin/vht.hpp LIBS vht_standin)
hapticd_daemon_test(vht_plugin
  LIBS hapticd::daemon hapticd::test_support vht_standin ${CMAKE_DL_LIBS}
  LABELS threads TIMEOUT 300
  DEPENDS hapticd-force-vht-standin)

# The daemon's own [record] (daemon/src/recording.cpp) on a participant of the test's own: its
# size limits hold within one sample when one pass takes thousands of queued samples.
hapticd_daemon_test(recording LIBS hapticd::daemon LABELS dds)
