# hapticd-force-bridge: one force device, opened through a force-device plug-in with hapticd's own
# loader (daemon/src/force_plugin.cpp), served to the `udp` plug-in over UDP
# (docs/FORCE_DEVICES.md, "The UDP protocol").
find_package(CLI11 REQUIRED)
add_executable(hapticd-force-bridge main.cpp)
target_include_directories(hapticd-force-bridge PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
target_link_libraries(hapticd-force-bridge PRIVATE hapticd::daemon hapticd::force_control
  hapticd::tools_common CLI11::CLI11 hapticd_warnings)
# On the host that has the vendor SDK (-DHAPTICD_VHT_ROOT=...), building the bridge builds the
# vht plug-in beside it, so `hapticd-force-bridge --plugin vht` finds it (docs/FORCE_DEVICES.md).
option(HAPTICD_BRIDGE_WITH_VHT "Build the vht plug-in with hapticd-force-bridge when the SDK is found" ON)
if(HAPTICD_BRIDGE_WITH_VHT AND TARGET hapticd-force-vht)
  add_dependencies(hapticd-force-bridge hapticd-force-vht)
endif()
