find_package(CLI11 REQUIRED)
add_executable(hapticd-glove-probe main.cpp)
target_link_libraries(hapticd-glove-probe PRIVATE hapticd::tools_common nlohmann_json::nlohmann_json hapticd::drivers_sim hapticd::drivers CLI11::CLI11
  hapticd_warnings)
