# Touch stage vs FCL (baseline) on the demo sculpture. FCL is a benchmark-only dependency (Debian
# libfcl-dev, tools/setup-deps), found with pkg-config; only its include directories and libraries
# are used, since its Cflags force -std=c++11.
pkg_check_modules(FCL REQUIRED fcl)
hapticd_add_bench(NAME bench_touch
  SOURCES bench_touch.cpp
  LIBS hapticd::collision ${FCL_LINK_LIBRARIES})
target_include_directories(bench_touch SYSTEM PRIVATE ${FCL_INCLUDE_DIRS})
target_compile_definitions(bench_touch PRIVATE HAPTICD_DEMO_SCENE="${HAPTICD_DEMO_SCENE}")
add_dependencies(bench_touch demo-scene)
