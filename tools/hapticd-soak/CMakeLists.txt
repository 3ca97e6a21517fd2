# hapticd-soak: runs the daemon headless on the simulated devices for a given time, subscribes to
# it over loopback DDS and injects faults on a seeded schedule; reports (text or --json) and exits
# non-zero when a check fails. tests/tools runs a 60 s soak (label soak) and tests the domain choice
# through the library.
find_package(CLI11 REQUIRED)
# soak.cpp the run's set-up and tear-down, faults.cpp the faults (one handler each),
# measurements.cpp what follows a fault, subscribers.cpp the soak's DDS readers, processes.cpp the
# daemon as a child and its /proc figures, config_rewrite.cpp its configuration, other_hand.cpp
# (two hands) the hand a fault was not injected into.
add_library(hapticd_soak_core STATIC soak.cpp faults.cpp measurements.cpp other_hand.cpp
  subscribers.cpp processes.cpp config_rewrite.cpp report.cpp domain.cpp)
target_include_directories(hapticd_soak_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hapticd_soak_core PUBLIC hapticd::tools_common hapticd::daemon_dds
  hapticd::drivers_sim hapticd::drivers hapticd::calibration hapticd::force_control Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json
  hapticd_warnings)
add_executable(hapticd-soak main.cpp)
target_link_libraries(hapticd-soak PRIVATE hapticd::tools_common hapticd_soak_core CLI11::CLI11 hapticd_warnings)
# The soak touches the generated demo scene (and refuses to start without it).
add_dependencies(hapticd-soak demo-scene)
target_compile_definitions(hapticd-soak PRIVATE
  HAPTICD_DEFAULT_CONFIG_DIR="${HAPTICD_DATA_DIR}")
