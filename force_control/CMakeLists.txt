# force_control: ideal contact forces, adaptation to the CyberForce / CyberGrasp limits,
# passivity, enable / ramp / fault-to-zero. See docs/FORCE_CONTROL.md.
hapticd_add_module(NAME force_control
  SOURCES
    src/adaptation.cpp
    src/controller.cpp
    src/guidance.cpp
    src/ideal.cpp
    src/limits.cpp
    src/passivity.cpp
    src/profiles.cpp
    src/settings.cpp
    src/udp_protocol.cpp
  DEPS hapticd::hand_model hapticd::drivers
  LIBS Eigen3::Eigen)

# Force-device plug-ins (hapticd/force_control/force_device_abi.h, docs/FORCE_DEVICES.md): shared
# objects the daemon dlopens for `kind = plugin`. Each exports only the ABI's entry point (its
# static libraries stay private to it: --exclude-libs), is named hapticd-force-NAME.so and is built
# next to the executables, where the daemon finds a plug-in given by its bare NAME; installed into
# HAPTICD_PLUGIN_DIR. Tests build theirs with the same function.
include(GNUInstallDirs)
set(HAPTICD_PLUGIN_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/hapticd CACHE INTERNAL "")
function(hapticd_add_force_plugin)
  cmake_parse_arguments(P "" "NAME" "SOURCES;LIBS;DEFINITIONS" ${ARGN})
  set(target hapticd-force-${P_NAME})
  add_library(${target} MODULE ${P_SOURCES})
  set_target_properties(${target} PROPERTIES PREFIX ""
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
    CXX_VISIBILITY_PRESET hidden C_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/force_control/include)
  target_compile_definitions(${target} PRIVATE ${P_DEFINITIONS})
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic>)
  target_link_libraries(${target} PRIVATE ${P_LIBS} hapticd_warnings)
  target_link_options(${target} PRIVATE -Wl,--exclude-libs,ALL)
endfunction()

# sim: drivers_sim's CyberForce and CyberGrasp behind the ABI (what hapticd-sim.ini loads).
hapticd_add_force_plugin(NAME sim SOURCES plugins/sim_plugin.cpp LIBS hapticd::drivers_sim)
install(TARGETS hapticd-force-sim LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/hapticd)

# udp: the device is served by hapticd-force-bridge over the protocol of udp_protocol.hpp.
hapticd_add_force_plugin(NAME udp SOURCES plugins/udp_plugin.cpp LIBS hapticd::force_control)
install(TARGETS hapticd-force-udp LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/hapticd)
