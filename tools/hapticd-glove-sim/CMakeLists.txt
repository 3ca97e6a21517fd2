find_package(CLI11 REQUIRED)
add_executable(hapticd-glove-sim main.cpp)
target_link_libraries(hapticd-glove-sim PRIVATE hapticd::tools_common hapticd::drivers_sim hapticd::drivers hapticd::calibration hapticd::daemon_bag CLI11::CLI11
  hapticd_warnings)
