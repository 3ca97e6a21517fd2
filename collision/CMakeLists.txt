# collision: scenes (assimp), the touch world (Bullet, float64 build), god-object proxies.
#
# Bullet: the float64 build (BT_USE_DOUBLE_PRECISION, libBulletCollision-float64). Contacts are
# resolved to micrometres on objects that can sit a metre or more from the world origin; single
# precision has ~0.1 um spacing at 1 m and ~0.5 um at 4 m, which eats the proxy's 10 um skin
# after a few sums, while the servo loop does everything else in double.
pkg_check_modules(BULLET64 REQUIRED bullet-float64)
find_library(HAPTICD_BULLET_COLLISION BulletCollision-float64 REQUIRED HINTS ${BULLET64_LIBRARY_DIRS})
find_library(HAPTICD_BULLET_LINEARMATH LinearMath-float64 REQUIRED HINTS ${BULLET64_LIBRARY_DIRS})
add_library(hapticd_bullet64 INTERFACE)
target_include_directories(hapticd_bullet64 SYSTEM INTERFACE ${BULLET64_INCLUDE_DIRS})
target_compile_definitions(hapticd_bullet64 INTERFACE BT_USE_DOUBLE_PRECISION)
target_link_libraries(hapticd_bullet64 INTERFACE ${HAPTICD_BULLET_COLLISION} ${HAPTICD_BULLET_LINEARMATH})

find_package(assimp REQUIRED)
# Levels of detail generated at load (meshopt_simplify, edge collapse): Debian libmeshoptimizer-dev.
find_package(meshoptimizer REQUIRED)

hapticd_add_module(NAME collision
  SOURCES
    src/scene_parser.cpp
    src/scene_loader.cpp
    src/scene_levels.cpp
    src/mesh_isolation.cpp
    src/touch_world.cpp
    src/touch_bvh.cpp
    src/touch_cache.cpp
    src/touch_proxy.cpp
    src/touch_phalanx.cpp
  DEPS hapticd::hand_model
  LIBS hapticd_bullet64 assimp::assimp meshoptimizer::meshoptimizer Eigen3::Eigen)

# hapticd-mesh-import: assimp in a process of its own, bounded in memory and CPU (load_mesh with
# MeshLimits::importer_path). assimp 5.2.5's PLY importer hangs on some malformed files and leaks
# on others (fuzz_mesh_loader): the daemon and hapticd-touch import through this helper, which
# lands in bin/ next to them (default_mesh_importer() looks beside the running executable).
add_executable(hapticd-mesh-import src/mesh_import_main.cpp)
target_link_libraries(hapticd-mesh-import PRIVATE hapticd::collision hapticd_warnings)
target_include_directories(hapticd-mesh-import PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
