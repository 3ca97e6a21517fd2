hapticd_add_bench(NAME bench_dds
  SOURCES bench_dds.cpp
  LIBS hapticd::daemon_dds)

# The servo loop (docs/BENCHMARKS.md, "Daemon"). Run: build/release/bin/bench_loop
hapticd_add_bench(NAME bench_loop
  SOURCES bench_loop.cpp
  LIBS hapticd::daemon hapticd::daemon_dds hapticd::drivers_sim hapticd::calibration
    hapticd::tools_common)
target_include_directories(bench_loop PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src
  ${PROJECT_SOURCE_DIR}/tests/support)

# A tick's force-device calls through the sim plug-in against the same devices in-process
# (docs/BENCHMARKS.md, "Force-device plug-ins"). Run: build/ci/bin/bench_force_plugin
hapticd_add_bench(NAME bench_force_plugin
  SOURCES bench_force_plugin.cpp
  LIBS hapticd::daemon hapticd::drivers_sim ${CMAKE_DL_LIBS})
add_dependencies(bench_force_plugin hapticd-force-sim)
target_include_directories(bench_force_plugin PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
