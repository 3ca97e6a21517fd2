hapticd_add_bench(NAME bench_dds
  SOURCES bench_dds.cpp
  LIBS hapticd::daemon_dds hapticd::tools_common)
target_include_directories(bench_dds PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)

# The servo loop (docs/BENCHMARKS.md, "Daemon"). Run: build/release/bin/bench_loop
hapticd_add_bench(NAME bench_loop
  SOURCES bench_loop.cpp
  LIBS hapticd::daemon hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
    hapticd::tools_common nlohmann_json::nlohmann_json)
target_include_directories(bench_loop PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src
  ${PROJECT_SOURCE_DIR}/tests/support)

# A level of detail or scale switch as the servo pays for it (docs/BENCHMARKS.md, "Levels of
# detail and scale"). Run: build/ci/bin/bench_view_switch
hapticd_add_bench(NAME bench_view_switch
  SOURCES bench_view_switch.cpp
  LIBS hapticd::daemon)
target_include_directories(bench_view_switch PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src
  ${PROJECT_SOURCE_DIR}/tests/support)
# DDS Security's cost on the hand-state hop: off, data signed, data encrypted, in the same run
# (docs/BENCHMARKS.md, "DDS Security").
# Also across a veth pair between two network namespaces, with ddsperf's figures in the same run.
hapticd_add_bench(NAME bench_dds_security
  SOURCES bench_dds_security.cpp
  LIBS hapticd::daemon_dds hapticd_keystore hapticd::tools_common hapticd::test_netns
    hapticd::drivers_sim hapticd::calibration hapticd::hand_model)
add_dependencies(bench_dds_security hapticd hapticd-echo)
target_include_directories(bench_dds_security PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
# A tick's force-device calls through the sim plug-in against the same devices in-process
# (docs/BENCHMARKS.md, "Force-device plug-ins"). Run: build/ci/bin/bench_force_plugin
hapticd_add_bench(NAME bench_force_plugin
  SOURCES bench_force_plugin.cpp
  LIBS hapticd::daemon hapticd::drivers_sim ${CMAKE_DL_LIBS})
add_dependencies(bench_force_plugin hapticd-force-sim)
target_include_directories(bench_force_plugin PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)

# The bag writer's sqlite cost per second of session, by page size (docs/BENCHMARKS.md,
# "Recording"). Run: build/ci/bin/bench_bag
hapticd_add_bench(NAME bench_bag SOURCES bench_bag.cpp LIBS hapticd::daemon_bag)
# The udp force-device path's round trip on loopback and across a veth, beside ping's in the same
# run (docs/BENCHMARKS.md, "The udp force-device path"). Run: build/ci/bin/bench_force_udp
hapticd_add_bench(NAME bench_force_udp
  SOURCES bench_force_udp.cpp
  LIBS hapticd::daemon hapticd::force_control hapticd::drivers hapticd::test_netns ${CMAKE_DL_LIBS})
add_dependencies(bench_force_udp hapticd-force-udp hapticd-force-sim hapticd-force-bridge)
target_include_directories(bench_force_udp PRIVATE ${PROJECT_SOURCE_DIR}/tests/daemon
  ${PROJECT_SOURCE_DIR}/tests/support ${PROJECT_SOURCE_DIR}/daemon/src)
target_compile_definitions(bench_force_udp PRIVATE HAPTICD_TEST_TIME_SCALE=1)
