# daemon: threads and the fixed-rate loop, configuration, real-time setup, signals, systemd.
# The DDS layer lives in daemon/dds/.
find_package(CLI11 REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

hapticd_add_module(NAME daemon
  SOURCES
    src/config.cpp
    src/config_keys.cpp
    src/config_validate.cpp
    src/log.cpp
    src/rt.cpp
    src/servo.cpp
    src/acquisition.cpp
    src/notify.cpp
    src/modules.cpp
    src/daemon.cpp
    src/commands.cpp
    src/guidance.cpp
    src/reload.cpp
    src/diagnostics.cpp
    src/watchdog.cpp
    src/dds_bridge.cpp
    src/scene_view.cpp
    src/force_plugin.cpp
    src/recording.cpp
  DEPS hapticd::hand_model hapticd::calibration hapticd::drivers
    hapticd::collision hapticd::force_control
  LIBS hapticd::daemon_dds hapticd::daemon_bag PkgConfig::SYSTEMD Threads::Threads
    PRIVATE nlohmann_json::nlohmann_json ${CMAKE_DL_LIBS})
# The force devices are plug-ins (force_plugin.cpp, dlopen): the shipped ones are built whenever the
# daemon is, next to the executables, where a bare `plugin = NAME` is looked for first.
add_dependencies(hapticd_daemon hapticd-force-sim)
target_compile_definitions(hapticd_daemon PRIVATE HAPTICD_PLUGIN_DIR="${HAPTICD_PLUGIN_DIR}")

# The daemon reports the project's version (hapticd/status).
target_compile_definitions(hapticd_daemon PRIVATE HAPTICD_VERSION="${PROJECT_VERSION}")

add_executable(hapticd src/main.cpp)
target_link_libraries(hapticd PRIVATE hapticd::daemon CLI11::CLI11 hapticd_warnings)
target_include_directories(hapticd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# hapticd imports scene meshes through hapticd-mesh-import (collision/), which it runs from its own
# bin/ folder: building hapticd builds it (tests, tools/run-sim and the soak get it that way).
add_dependencies(hapticd hapticd-mesh-import)

add_subdirectory(dds)
add_subdirectory(bag)

# The `sim` force-device plug-in (docs/FORCE_DEVICES.md): drivers_sim's CyberForce and CyberGrasp
# behind the ABI, what hapticd-sim.ini loads; with motion=bag:DIR it serves a bag's recorded
# wrist poses through daemon/bag's DDS-free reader. Built here, in the daemon module, because it
# uses that reader (a module depends only on modules before it); hapticd_add_force_plugin and the
# plug-ins' shared helpers (plugin_items.hpp) are force_control's.
hapticd_add_force_plugin(NAME sim SOURCES plugins/sim_plugin.cpp
  LIBS hapticd::drivers_sim hapticd::daemon_bag_read)
target_include_directories(hapticd-force-sim PRIVATE ${PROJECT_SOURCE_DIR}/force_control/plugins)
install(TARGETS hapticd-force-sim LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/hapticd)
