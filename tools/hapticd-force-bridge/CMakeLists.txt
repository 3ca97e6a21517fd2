# hapticd-force-bridge: one force device, opened through a force-device plug-in with hapticd's own
# loader (daemon/src/force_plugin.cpp), served to the `udp` plug-in over UDP
# (docs/FORCE_DEVICES.md, "The UDP protocol").
find_package(CLI11 REQUIRED)
add_executable(hapticd-force-bridge main.cpp)
target_include_directories(hapticd-force-bridge PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
target_link_libraries(hapticd-force-bridge PRIVATE hapticd::daemon hapticd::force_control
  hapticd::tools_common CLI11::CLI11 hapticd_warnings)
