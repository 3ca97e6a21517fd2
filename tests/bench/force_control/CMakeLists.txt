hapticd_add_bench(NAME bench_force_control
  SOURCES bench_force_control.cpp
  LIBS hapticd::force_control)
target_include_directories(bench_force_control PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
