# hapticd-explore: analyses a recorded session (a bag's /hapticd/contacts) against its scene.
# hapticd_explore (the coverage computation) is what the tool prints and the tests check.
find_package(CLI11 REQUIRED)
add_library(hapticd_explore STATIC coverage.cpp path.cpp)
target_include_directories(hapticd_explore PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hapticd_explore PUBLIC hapticd::daemon_bag hapticd::collision
  hapticd::force_control PRIVATE hapticd_warnings)
add_executable(hapticd-explore main.cpp)
target_link_libraries(hapticd-explore PRIVATE hapticd_explore hapticd::tools_common
  hapticd::calibration
  nlohmann_json::nlohmann_json CLI11::CLI11 hapticd_warnings)
# Imports meshes through hapticd-mesh-import at run time (next to it in bin/).
add_dependencies(hapticd-explore hapticd-mesh-import)
