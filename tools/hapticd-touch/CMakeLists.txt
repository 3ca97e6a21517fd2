find_package(CLI11 REQUIRED)
add_executable(hapticd-touch main.cpp)
target_link_libraries(hapticd-touch PRIVATE hapticd::tools_common nlohmann_json::nlohmann_json hapticd::collision hapticd::force_control CLI11::CLI11
  hapticd_warnings)
# Imports meshes through hapticd-mesh-import at run time (next to it in bin/).
add_dependencies(hapticd-touch hapticd-mesh-import)
