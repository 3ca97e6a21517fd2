# hapticd-ctl COMMAND [ARG]: sends a command to the running daemon and prints its reply.
find_package(CLI11 REQUIRED)
add_executable(hapticd-ctl main.cpp)
target_link_libraries(hapticd-ctl PRIVATE hapticd::tools_common nlohmann_json::nlohmann_json hapticd::daemon_dds CLI11::CLI11 hapticd_warnings)
