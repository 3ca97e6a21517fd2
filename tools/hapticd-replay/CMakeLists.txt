# hapticd-replay: publishes a bag hapticd-record wrote back on DDS with its original timing (the
# topic table is the daemon module's hapticd::daemon_bag library).
find_package(CLI11 REQUIRED)
find_package(SQLite3 REQUIRED)
add_executable(hapticd-replay main.cpp)
target_link_libraries(hapticd-replay PRIVATE hapticd::daemon_bag hapticd::tools_common
  hapticd::daemon_dds SQLite::SQLite3 CLI11::CLI11 hapticd_warnings)
