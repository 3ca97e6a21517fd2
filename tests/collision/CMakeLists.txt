hapticd_add_test(NAME collision_scene_test
  SOURCES scene_test.cpp
  LIBS hapticd::collision)
hapticd_add_test(NAME collision_touch_test
  SOURCES touch_test.cpp touch_two_hands_test.cpp
  LIBS hapticd::collision hapticd::test_support)
hapticd_add_test(NAME collision_demo_scene_test
  SOURCES demo_scene_test.cpp
  LIBS hapticd::collision hapticd::force_control)
# The demo tour's clearance by the exact closest point on a triangle (collision/src/geometry.hpp).
target_include_directories(collision_demo_scene_test PRIVATE ${PROJECT_SOURCE_DIR}/collision/src)
target_compile_definitions(collision_demo_scene_test PRIVATE HAPTICD_DEMO_SCENE="${HAPTICD_DEMO_SCENE}")
add_dependencies(collision_demo_scene_test demo-scene)

hapticd_add_test(NAME collision_touch_cli_test
  SOURCES touch_cli_test.cpp
  LIBS hapticd::collision nlohmann_json::nlohmann_json)
target_compile_definitions(collision_touch_cli_test PRIVATE HAPTICD_DEMO_SCENE="${HAPTICD_DEMO_SCENE}")
add_dependencies(collision_touch_cli_test demo-scene hapticd-touch hapticd-mesh-import)

# load_mesh through hapticd-mesh-import: same result, hangs killed, crashes and lies refused.
hapticd_add_test(NAME collision_mesh_import_test
  SOURCES mesh_import_test.cpp
  LIBS hapticd::collision)
add_dependencies(collision_mesh_import_test hapticd-mesh-import)
hapticd_add_test(NAME collision_levels_test
  SOURCES levels_test.cpp
  LIBS hapticd::collision hapticd_bullet64)
target_include_directories(collision_levels_test PRIVATE ${PROJECT_SOURCE_DIR}/collision/src)
