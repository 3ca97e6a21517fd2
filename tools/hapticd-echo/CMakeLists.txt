# hapticd-echo TOPIC: prints the samples of a hapticd topic (like `ros2 topic echo`), or with
# --rate their rate and sequence gaps.
find_package(CLI11 REQUIRED)
add_executable(hapticd-echo main.cpp printer.cpp)
target_link_libraries(hapticd-echo PRIVATE hapticd::tools_common nlohmann_json::nlohmann_json hapticd::daemon_dds CLI11::CLI11 hapticd_warnings)
