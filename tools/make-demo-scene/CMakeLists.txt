# make-demo-scene: generates the demo scene's meshes. The build runs it and places the meshes
# beside a copy of config/scenes/demo.ini in ${CMAKE_BINARY_DIR}/config/scenes/, so the
# repository ships no mesh (the 100k-triangle sculpture is ~2 MB as binary PLY).
find_package(CLI11 REQUIRED)
add_executable(make-demo-scene main.cpp)
target_link_libraries(make-demo-scene PRIVATE hapticd::tools_common CLI11::CLI11 Eigen3::Eigen hapticd_warnings)

set(HAPTICD_DEMO_SCENE_DIR ${CMAKE_BINARY_DIR}/config/scenes CACHE INTERNAL "")
set(HAPTICD_DEMO_SCENE ${HAPTICD_DEMO_SCENE_DIR}/demo.ini CACHE INTERNAL "")
add_custom_command(
  OUTPUT ${HAPTICD_DEMO_SCENE_DIR}/meshes/demo-sculpture.ply ${HAPTICD_DEMO_SCENE_DIR}/meshes/demo-shell.ply
  COMMAND make-demo-scene --out ${HAPTICD_DEMO_SCENE_DIR}/meshes
  DEPENDS make-demo-scene
  COMMENT "Generating the demo scene's meshes"
  VERBATIM)
add_custom_command(
  OUTPUT ${HAPTICD_DEMO_SCENE}
  COMMAND ${CMAKE_COMMAND} -E copy ${PROJECT_SOURCE_DIR}/config/scenes/demo.ini ${HAPTICD_DEMO_SCENE}
  DEPENDS ${PROJECT_SOURCE_DIR}/config/scenes/demo.ini
  VERBATIM)
add_custom_target(demo-scene ALL
  DEPENDS ${HAPTICD_DEMO_SCENE} ${HAPTICD_DEMO_SCENE_DIR}/meshes/demo-sculpture.ply)
